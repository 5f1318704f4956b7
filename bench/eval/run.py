"""`hyreach eval`: run the trial plan (resumable), then write the tables and plots.

hyreach eval --scenes open,obstacle,clutter,holes --methods ours,no-shape,rigid-only,img2act
    --trials 11 --seed 0 --out out/eval/full [--workers 2] [--url URL] [--taus 0,5,12]

A scene is a name (a built-in, or a file in HYREACH_SCENES_DIR) or a scene file (copied into
OUT/scenes/ for the embedded stack's arms; its trials are keyed by the file's stem).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from bench.eval.records import TrialLog, TrialRecord
from bench.eval.trials import TrialSpec, trial_plan
from clients.cli.eval_commands import PLAN_ITERATIONS  # the CLI defines `hyreach eval`
from hyreach.errors import HyReachError
from server.schemas import ReachOptions
from sim_backend.scenes import SceneCatalog, looks_like_path, scenes_dirs_from_env, service_scenes


def _csv(text: str) -> list[str]:
    return [x.strip() for x in text.split(",") if x.strip()]


def _seeds(text: str) -> list[int]:
    """Scene seeds from "1000-1007" or "1000,1003,1010" (ranges inclusive)."""
    out: list[int] = []
    for part in _csv(text):
        lo, sep, hi = part.partition("-")
        try:
            out += list(range(int(lo), int(hi) + 1)) if sep else [int(lo)]
        except ValueError:
            raise HyReachError(f"--scene-seeds {part!r}: expected N or N-M") from None
    return out


def _options(pairs: list[str]) -> dict[str, Any]:
    """--option KEY=VALUE pairs as ReachOptions fields (validated; JSON values)."""
    out: dict[str, Any] = {}
    for p in pairs:
        key, sep, value = p.partition("=")
        if not sep:
            raise HyReachError(f"--option {p!r}: expected KEY=VALUE")
        try:
            out[key] = json.loads(value)
        except ValueError:
            out[key] = value
    for banned in ("method", "tau", "score_object"):
        if banned in out:
            raise HyReachError(f"--option {banned}: set by the harness per trial")
    try:
        ReachOptions(**out)
    except ValueError as exc:
        raise HyReachError(f"--option: {exc}") from None
    return out


def eval_scenes(refs: list[str], url: str | None, out: Path) -> tuple[list[str], SceneCatalog]:
    """The trials' scene names and the catalog resolving them (goals, phrases): scene files are
    copied into OUT/scenes/ for the embedded stack's arms and named by their stem; names also
    resolve in HYREACH_SCENES_DIR. A bad scene raises `SceneError` on one line."""
    files = [r for r in refs if looks_like_path(r)]
    if url and files:
        raise HyReachError(
            f"scene file {files[0]}: the arm nodes behind --url resolve scene names only; put "
            "the file in their scenes directory (--scenes-dir), point HYREACH_SCENES_DIR here "
            "at it too and pass its stem"
        )
    return service_scenes(refs, scenes_dirs_from_env(), out / "scenes")


def _progress(total: int) -> Any:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        transient=False,
    )


def run_eval(args: argparse.Namespace) -> list[TrialRecord]:
    """Run every trial of the plan not yet in DIR/trials.jsonl; returns all records."""
    from rich.console import Console

    from bench.eval import img2act as i2a
    from bench.eval import service

    out = Path(args.out)
    scenes, catalog = eval_scenes(_csv(args.scenes), args.url, out)
    methods = _csv(args.methods)
    taus = [int(t) for t in _csv(args.taus)] if args.taus else []
    options = _options(args.option or [])
    if (
        getattr(args, "plan_iterations", PLAN_ITERATIONS) > 0
    ):  # budgets in iterations: the run reproduces under any load
        options.setdefault("plan_iterations", getattr(args, "plan_iterations", PLAN_ITERATIONS))
    log = TrialLog(out)
    seeds = _seeds(args.scene_seeds) if getattr(args, "scene_seeds", "") else None
    plan = trial_plan(scenes, methods, args.trials, args.seed, taus, seeds, catalog)
    done = {r.key for r in log.load() if not (args.retry_not_run and r.status == "not_run")}
    todo = [s for s in plan if s.key not in done]
    console = Console(stderr=True)
    console.print(
        f"{len(plan)} trials planned, {len(plan) - len(todo)} already in {log.path}, "
        f"{len(todo)} to run"
    )
    (out / "run.json").write_text(
        json.dumps({"argv": sys.argv, **vars(args)}, indent=2, default=str)
    )
    models = getattr(args, "img2act_models", None) or i2a.default_models()
    via_service = [s for s in todo if s.method != "img2act"]
    in_process = [s for s in todo if s.method == "img2act"]
    ok = [0]

    with _progress(len(todo)) as bar:
        task = bar.add_task("trials", total=len(todo))

        def on_record(rec: TrialRecord) -> None:
            log.append(rec)
            ok[0] += bool(rec.sr_2cm)
            bar.update(task, advance=1, description=f"trials (SR@2cm {ok[0]})")
            bar.console.log(
                f"{rec.key}: {rec.state or rec.status} sr_2cm={rec.sr_2cm} "
                f"touch={rec.sr_touch} err={rec.trans_err_cm} cm {rec.reason[:60]}"
            )

        def on_error(spec: TrialSpec, exc: Exception) -> None:
            bar.console.log(f"[red]{spec.key}: not run ({type(exc).__name__}: {exc})")

        for spec in in_process:
            on_record(i2a.run_img2act_trial(spec, out, models, catalog))
        if via_service:
            workers = max(1, min(args.workers, len(via_service)))
            stack = None
            if args.url:
                from clients.cli.reach_commands import connection

                url, key = connection(args.url, args.api_key)
                gateway = service.Gateway(url, key)
            else:
                rigid = any(s.method == "rigid-only" for s in via_service)
                bar.console.log(f"starting the embedded stack ({workers} arm(s) per kind)")
                stack, gateway = service.start_embedded(
                    out, workers, rigid, args.ready_timeout, catalog.dirs
                )
            try:
                from clients.python import HyReachClient

                with HyReachClient(gateway.url, gateway.api_key) as c:
                    needed = {
                        service.arm_id(s.method, k) for s in via_service for k in range(workers)
                    }
                    service.check_arms(c, sorted(needed))
                service.run_trials(gateway, via_service, workers, options, out, on_record, on_error)
            finally:
                if stack is not None:
                    stack.stop()
    return log.load()


def cmd_eval(args: argparse.Namespace) -> int:
    records = run_eval(args)
    if not args.no_report:
        from bench.eval.report import write_report

        paths = write_report(records, Path(args.out), Path(args.control_ablation))
        print(json.dumps({"trials": len(records), **{k: str(v) for k, v in paths.items()}}))
    return 0

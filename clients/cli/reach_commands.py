"""`hyreach reach "TEXT"`: ask a gateway for a reach, follow it with a live progress bar, save
its pictures and events; `hyreach openapi`: write (or check) openapi/openapi.json."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from hyreach.errors import HyReachError

STATE_FILE = Path.home() / ".cache" / "hyreach" / "serve.json"
DEFAULT_URL = "http://127.0.0.1:8000"
STAGES = ("EXPLORING", "RECONSTRUCTING", "DETECTING", "PLANNING", "EXECUTING")
_CHECKOUT = Path(__file__).resolve().parents[2]
# the committed document in a checkout; from an installed wheel (the folder above `clients` is
# site-packages), openapi/openapi.json under the current directory
_DOC_ROOT = _CHECKOUT if (_CHECKOUT / "pyproject.toml").is_file() else Path()
OPENAPI = _DOC_ROOT / "openapi" / "openapi.json"


def connection(url: str | None, api_key: str | None) -> tuple[str, str]:
    """URL and key: the flags, else HYREACH_URL / HYREACH_API_KEY, else what `hyreach serve`
    wrote to ~/.cache/hyreach/serve.json."""
    saved: dict[str, str] = {}
    if STATE_FILE.exists():
        try:
            saved = json.loads(STATE_FILE.read_text())
        except ValueError:
            saved = {}
    url = url or os.environ.get("HYREACH_URL") or saved.get("url") or DEFAULT_URL
    key = api_key or os.environ.get("HYREACH_API_KEY") or saved.get("api_key")
    if not key:
        raise HyReachError("no API key: pass --api-key, set HYREACH_API_KEY or run `hyreach serve`")
    return url, key


def follow(client: Any, job_id: str, out: Path | None, quiet: bool) -> dict[str, Any]:
    """Stream the job's events with a progress bar (stages, then waypoints); returns the
    final event's data. Events go to out/events.jsonl when `out` is given."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    console = Console(stderr=True, quiet=quiet)
    log = (out / "events.jsonl").open("w") if out else None
    final: dict[str, Any] = {}
    with Progress(
        TextColumn("{task.description:<28}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        console=console,
        transient=False,
    ) as bar:
        stages = bar.add_task("queued", total=len(STAGES))
        waypoints = bar.add_task("waypoints", total=None, visible=False)
        for ev in client.events(job_id):
            if log:
                log.write(ev.model_dump_json() + "\n")
            d = ev.data
            if ev.type == "state" and d.get("state") in STAGES:
                bar.update(
                    stages, completed=STAGES.index(d["state"]), description=d["state"].lower()
                )
                if d["state"] == "EXECUTING":
                    bar.update(waypoints, total=d.get("waypoints"), visible=True)
            elif ev.type == "view":
                console.log(f"view {d['index']} captured")
            elif ev.type == "detection":
                found = "found" if d.get("found") else "not found"
                console.log(f"goal {found} {d.get('label', '')} ({d.get('candidates')} candidates)")
            elif ev.type == "plan":
                console.log(f"plan: {d['waypoints']} waypoints, cost {d['cost']:.3f}")
            elif ev.type in ("plan_failed", "worker_failover"):
                console.log(f"{ev.type}: {d.get('reason') or d.get('why')}")
            elif ev.type == "look_again":
                at = ", ".join(f"{v:.2f}" for v in d["look_at"])
                console.log(f"no plan: looking again at ({at}) m, round {d['round']}")
            elif ev.type == "waypoint":
                bar.update(waypoints, completed=d["index"] + 1)
            elif ev.type == "final":
                bar.update(stages, completed=len(STAGES), description=d["state"].lower())
                final = d
    if log:
        log.close()
    return final


def save_artifacts(client: Any, job_id: str, out: Path) -> list[str]:
    names = client.artifacts(job_id)
    for name in names:
        (out / name).write_bytes(client.artifact(job_id, name))
    return names


def _check_scene_name(scene: str | None) -> None:
    """A reach names its scene; a file cannot travel to the arm node (`hyreach serve --scene
    FILE` stages one for its own arm)."""
    from sim_backend.scenes import looks_like_path
    from sim_backend.scenes.catalog import SCENE_NAME

    if scene is not None and looks_like_path(scene):
        raise HyReachError(
            f"--scene {scene}: a reach names a scene the arm node resolves; put the file in the "
            "node's scenes directory (--scenes-dir, HYREACH_SCENES_DIR) and pass its stem, or "
            "run `hyreach serve --scene FILE`"
        )
    if scene is not None and not SCENE_NAME.match(scene):
        raise HyReachError(f"--scene {scene!r}: a scene name is [A-Za-z0-9_-], 1 to 64 characters")


def run_reach(args: argparse.Namespace) -> dict[str, Any]:
    """Submit, optionally follow and save; returns the summary printed."""
    from clients.python import HyReachClient

    _check_scene_name(args.scene)
    url, key = connection(args.url, args.api_key)
    options = {"method": args.method, "tau": args.tau, "time_budget": args.time_budget}
    with HyReachClient(url, key) as client:
        job = client.reach(
            args.text, arm_id=args.arm, scene=args.scene, seed=args.seed, options=options
        )
        if not args.follow:
            return job.model_dump(mode="json")
        out = Path(args.out) / job.id
        out.mkdir(parents=True, exist_ok=True)
        final = follow(client, job.id, out, quiet=args.json)
        saved = save_artifacts(client, job.id, out)
        summary = {
            "job": job.id,
            "url": f"{url}{job.url}",
            **final,
            "saved": str(out),
            "pictures": saved,
        }
        (out / "result.json").write_text(json.dumps(summary, indent=2))
        return summary


def cmd_reach(args: argparse.Namespace) -> int:
    summary = run_reach(args)
    if args.json or not args.follow:
        print(json.dumps(summary, indent=2))
    else:
        _print_summary(summary)
    return 0 if summary.get("state", "DONE") in ("DONE", "QUEUED") else 1


def _print_summary(s: dict[str, Any]) -> None:
    from rich.console import Console

    r = s.get("result") or {}
    c = Console()
    c.print(f"[bold]{s.get('state')}[/bold] {s.get('reason', '')}  job {s['job']}")
    if r:
        err = r.get("tip_error_m")
        dist = r.get("target_distance_m")
        c.print(
            f"reached: {r.get('reached')}  tip error {err * 100:.2f} cm"
            if err is not None
            else f"reached: {r.get('reached')}"
        )
        if dist is not None:
            c.print(f"tip to the perceived target's surface: {dist * 100:.2f} cm")
        c.print(
            "timings (s): " + ", ".join(f"{k} {v:.2f}" for k, v in r.get("timings_s", {}).items())
        )
    c.print(f"saved to {s['saved']}: {', '.join(s['pictures'])}")


def add_reach_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scene",
        default=None,
        help="reset the simulated arm into this scene first: a built-in or a scene in the arm "
        "node's scenes directory, by name (serve: also a scene file)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--arm", default="arm0", help="arm id")
    p.add_argument("--method", choices=("ours", "no-shape", "rigid-only"), default="ours")
    p.add_argument("--tau", type=int, default=6)
    p.add_argument("--time-budget", type=float, default=4.0, help="planning budget, s")
    p.add_argument("--json", action="store_true", help="print the result as JSON only")
    p.add_argument("--out", default="out/reach", help="pictures and events go to OUT/<job id>/")


def cmd_openapi(args: argparse.Namespace) -> int:
    from server.openapi_doc import openapi_text

    text = openapi_text()
    path = Path(args.out)
    if args.check:
        if not path.exists() or path.read_text() != text:
            print(f"{path} is out of date: run `hyreach openapi`", file=sys.stderr)
            return 1
        return 0
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    print(path)
    return 0


def add_parsers(sub: Any) -> None:
    r = sub.add_parser("reach", help="reach an object named in plain words, through a gateway")
    r.add_argument("text", help='the goal, e.g. "the red apple"')
    r.add_argument(
        "--url", default=None, help=f"gateway URL (default: hyreach serve's, or {DEFAULT_URL})"
    )
    r.add_argument("--api-key", default=None, help="default: HYREACH_API_KEY or hyreach serve's")
    r.add_argument(
        "--follow", action="store_true", help="follow with a progress bar, save pictures"
    )
    add_reach_arguments(r)
    r.set_defaults(func=cmd_reach)
    o = sub.add_parser("openapi", help="write the gateway's OpenAPI document")
    o.add_argument("--out", default=str(OPENAPI))
    o.add_argument("--check", action="store_true", help="exit 1 when the file is out of date")
    o.set_defaults(func=cmd_openapi)

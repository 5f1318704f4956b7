"""Running trials through the service: POST /reach (scene, seed, method, tau, score_object),
the WebSocket events to the final one, the job's pictures saved; K arms in parallel, one
thread each. The embedded stack is a `hyreach serve`-like one whose arms serve `truth`."""

from __future__ import annotations

import itertools
import json
import queue
import secrets
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.eval.records import TrialRecord
from bench.eval.trials import TrialSpec
from clients.python.client import GatewayError
from hyreach.errors import HyReachError
from server.stack import ArmSpec, Stack, StackSpec

STAGES = ("EXPLORING", "RECONSTRUCTING", "DETECTING", "PLANNING", "EXECUTING")
TERMINAL = ("DONE", "FAILED", "CANCELLED")
KEPT = (
    "tip_start.png",
    "tip_mid1.png",
    "tip_mid2.png",
    "tip_end.png",
    "path.png",
    "final_tip.png",
    "final_back.png",
)
MAX_HARNESS_ERRORS = 3  # consecutive trials the harness could not run: the stack is gone


class EvalError(HyReachError):
    """The evaluation could not go on (no gateway, missing arms, the stack died)."""


def arm_id(method: str, k: int) -> str:
    """Arm k for `method`: rigid-only trials run on the Rigid Only arms rigid0.., the others
    on the hybrid arms arm0.."""
    return f"rigid{k}" if method == "rigid-only" else f"arm{k}"


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def embedded_spec(
    out: Path, workers: int, rigid: bool, scenes_dirs: tuple[Path, ...] = ()
) -> StackSpec:
    """The stack for `workers` parallel trials: that many hybrid arms (and Rigid Only arms
    when needed), planning and control workers; perception workers likewise. The arms also
    resolve scene names in `scenes_dirs`."""
    arms = [ArmSpec(id=arm_id("ours", k)) for k in range(workers)]
    if rigid:
        arms += [ArmSpec(id=arm_id("rigid-only", k), backend="rigid-only") for k in range(workers)]
    return StackSpec(
        hub_port=_port(),
        http_port=_port(),
        api_key=secrets.token_urlsafe(24),
        db_path=out / "gateway" / "jobs.db",
        scene="open",
        scenes_dirs=scenes_dirs,
        perception=workers,
        planning=workers,
        control=workers,
        log_dir=out / "logs",
        arms=tuple(arms),
        expose_truth=True,
    )


def _stage_times(events: list[Any]) -> tuple[dict[str, float], str | None]:
    """Seconds in each state (summed over rounds) from the state events, and the last stage
    entered before the end."""
    states = [(e.time, e.data.get("state")) for e in events if e.type == "state"]
    spent: dict[str, float] = {}
    last = None
    for (t, s), (t_next, _) in itertools.pairwise(states):
        if s in STAGES:
            spent[s] = round(spent.get(s, 0.0) + t_next - t, 4)
            last = s
    return spent, last


def record_from_events(
    spec: TrialSpec, arm: str, job_id: str, events: list[Any], wall: float, started: float
) -> TrialRecord:
    """The trial record of a finished job from its events (the final one last)."""
    final = events[-1].data
    res = final.get("result") or {}
    stage_s, last = _stage_times(events)
    scores = {e.data.get("phase"): e.data for e in events if e.type == "score"}
    # the first EXECUTING mark: a correction round executes (and marks) again
    before = next(
        (e.data for e in events if e.type == "score" and e.data.get("phase") == "executing"), None
    )
    end = scores.get("end", {})
    contacts: dict[str, Any] = {}
    if end.get("available"):
        contacts = {k: end.get(k) for k in ("max_soft_links", "rigid_objects", "soft_objects")}
        if "rigid_parts" in end:  # in the score events since session 11
            contacts["rigid_parts"] = end["rigid_parts"]
        contacts["visible_pixels"] = end.get("visible_pixels")
        # self-contact: in the score events of gateways since issue 18 (absent before)
        contacts |= {k: end[k] for k in ("self_contacts", "self_pairs") if k in end}
        # the waypoint a rigid link first touched on, in the first execution that touched
        firsts = [
            e.data.get("rigid_first_waypoint")
            for e in events
            if e.type == "score" and e.data.get("phase") == "end"
        ]
        contacts["rigid_first_waypoint"] = next((f for f in firsts if f is not None), None)
        if before is not None:
            for k in ("rigid_contacts", "soft_contacts", "self_contacts"):
                if k in end and k in before:
                    contacts[f"{k}_exec"] = int(end[k]) - int(before[k])
    err = res.get("tip_error_m")
    return TrialRecord.for_spec(
        spec,
        arm_id=arm,
        job_id=job_id,
        state=final.get("state"),
        reason=final.get("reason", ""),
        failed_stage=last if final.get("state") != "DONE" else None,
        scored=res.get("sr_2cm") is not None,
        sr_2cm=res.get("sr_2cm"),
        sr_touch=res.get("sr_touch"),
        trans_err_cm=res.get("trans_err_cm"),
        init_delta_cm=res.get("init_delta_cm"),
        rigid_contacts=res.get("rigid_contacts"),
        soft_contacts=res.get("soft_contacts"),
        reached=res.get("reached"),
        tip_error_cm=None if err is None else round(100 * err, 3),
        views=res.get("views"),
        waypoints=res.get("waypoints"),
        timings_s=res.get("timings_s") or {},
        stage_s=stage_s,
        wall_s=round(wall, 3),
        started=started,
        **contacts,
    )


def refused_goal(exc: GatewayError) -> bool:
    """Whether the gateway refused the request's goal text (a 422 on `goal`: words the query
    reader does not know), as opposed to a harness or service fault."""
    detail = exc.detail if isinstance(exc.detail, list) else []
    return exc.status == 422 and any(
        isinstance(e, dict) and list(e.get("loc", ()))[-1:] == ["goal"] for e in detail
    )


def trial_dir(out: Path, key: str) -> Path:
    return out / "trials" / key.replace("/", "_")


def run_trial(
    client: Any, spec: TrialSpec, arm: str, options: dict[str, Any], out: Path
) -> TrialRecord:
    """One trial through the gateway `client` on arm `arm`; its events and pictures go to
    out/trials/<key>/."""
    opts = {**options, "tau": spec.tau, "score_object": spec.goal_object}
    opts["method"] = spec.method
    started = time.time()
    t0 = time.perf_counter()
    try:
        job = client.reach(
            spec.goal_phrase, arm_id=arm, scene=spec.scene, seed=spec.scene_seed, options=opts
        )
    except GatewayError as exc:
        if not refused_goal(exc):
            raise
        # the goal's words refused at submission: a trial that reached nothing, scored so
        return TrialRecord.for_spec(
            spec,
            arm_id=arm,
            state="FAILED",
            reason=f"refused: {exc}",
            failed_stage="SUBMITTED",
            scored=True,
            sr_2cm=False,
            sr_touch=False,
            reached=False,
            wall_s=round(time.perf_counter() - t0, 3),
            started=started,
        )
    events = list(client.events(job.id))
    wall = time.perf_counter() - t0
    if not events or events[-1].type != "final":
        raise EvalError(f"job {job.id}: the event stream ended without a final event")
    rec = record_from_events(spec, arm, job.id, events, wall, started)
    d = trial_dir(out, spec.key)
    d.mkdir(parents=True, exist_ok=True)
    with (d / "events.jsonl").open("w") as f:
        for e in events:
            f.write(e.model_dump_json() + "\n")
    saved = ["events.jsonl"]
    for name in client.artifacts(job.id):
        if name in KEPT:
            (d / name).write_bytes(client.artifact(job.id, name))
            saved.append(name)
    return rec.model_copy(update={"artifacts": saved})


@dataclass
class Gateway:
    url: str
    api_key: str


def check_arms(client: Any, needed: list[str]) -> None:
    live = client.workers().get("arm", [])
    missing = [a for a in needed if a not in live]
    if missing:
        raise EvalError(
            f"the gateway has no live arm {', '.join(missing)} (live arms: {live or 'none'}); "
            "start them with `hyreach worker arm --id ID --expose-truth` (rigid-only trials: "
            "--backend rigid-only, ids rigid0..)"
        )


def run_trials(
    gateway: Gateway,
    specs: list[TrialSpec],
    workers: int,
    options: dict[str, Any],
    out: Path,
    on_record: Callable[[TrialRecord], None],
    on_error: Callable[[TrialSpec, Exception], None],
) -> None:
    """Run `specs` on `workers` arms at once (thread k drives arm k); each finished record
    goes to `on_record`. Stops with `EvalError` after repeated harness failures."""
    from clients.python import HyReachClient

    todo: queue.Queue[TrialSpec] = queue.Queue()
    for s in specs:
        todo.put(s)
    errors = [0]
    fatal: list[Exception] = []
    lock = threading.Lock()

    def work(k: int) -> None:
        with HyReachClient(gateway.url, gateway.api_key, timeout=60) as client:
            while not fatal:
                try:
                    spec = todo.get_nowait()
                except queue.Empty:
                    return
                try:
                    rec = run_trial(client, spec, arm_id(spec.method, k), options, out)
                except Exception as exc:  # harness-side: not recorded, so a rerun retries it
                    on_error(spec, exc)
                    with lock:
                        errors[0] += 1
                        if errors[0] >= MAX_HARNESS_ERRORS:
                            fatal.append(exc)
                    continue
                with lock:
                    errors[0] = 0
                on_record(rec)

    threads = [threading.Thread(target=work, args=(k,), daemon=True) for k in range(workers)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    if fatal:
        raise EvalError(f"stopped after {MAX_HARNESS_ERRORS} trials failed to run: {fatal[0]}")


def start_embedded(
    out: Path, workers: int, rigid: bool, ready_timeout: float, scenes_dirs: tuple[Path, ...] = ()
) -> tuple[Stack, Gateway]:
    spec = embedded_spec(out, workers, rigid, scenes_dirs)
    stack = Stack(spec).start()
    try:
        stack.wait_ready(ready_timeout)
    except Exception:
        stack.stop()
        raise
    (out / "stack.json").write_text(
        json.dumps({"url": spec.url, "arms": [a.id for a in spec.arm_nodes()]}, indent=2)
    )
    return stack, Gateway(spec.url, spec.api_key)

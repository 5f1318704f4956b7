"""`hyreach serve`: the embedded deployment (zenoh hub, gateway, a worker of each kind and a
simulated arm, each its own process, peers on loopback); Ctrl-C stops it cleanly. It
supervises its children: a dead one is reported and restarted, at most `--max-restarts` times
within `--restart-window` s, after which the whole stack stops and exits non-zero with the
reason. With `--reach TEXT` it runs that reach once everything is up, prints the result and
stops. `--scene` is a scene name (a built-in, or a file in `--scenes-dir`) or a scene file,
which is copied into `<--logs>/scenes/` for the arm node and sent by its stem. Logs:
`<--logs>/<process>.log` (output) and `<process>.jsonl` (JSON lines, every process's events;
`serve.jsonl` the supervisor's)."""

from __future__ import annotations

import argparse
import json
import os
import secrets
import signal
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

from clients.cli.reach_commands import STATE_FILE, _print_summary, add_reach_arguments, run_reach

if TYPE_CHECKING:
    from server.stack import Stack


def _write_state(url: str, key: str) -> None:
    STATE_FILE.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(STATE_FILE, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        json.dump({"url": url, "api_key": key}, f)


def _supervise(stack: Stack, stop: threading.Event, done: threading.Event | None = None) -> None:
    """Check the children twice a second until `stop` (or `done`) is set; a child past its
    restart bound raises `StackError`."""
    while not stop.wait(0.5) and not (done is not None and done.is_set()):
        stack.check()


def _reach_in_thread(
    ns: argparse.Namespace, stack: Stack, stop: threading.Event
) -> dict[str, Any] | None:
    """Run the one-shot reach in a thread while this one supervises the stack; None when
    interrupted (Ctrl-C)."""
    done = threading.Event()
    out: dict[str, Any] = {}

    def run() -> None:
        try:
            out["summary"] = run_reach(ns)
        except BaseException as exc:  # re-raised in the supervising thread
            out["error"] = exc
        finally:
            done.set()

    threading.Thread(target=run, name="reach", daemon=True).start()
    _supervise(stack, stop, done)
    if "error" in out:
        raise out["error"]
    summary: dict[str, Any] | None = out.get("summary")
    return summary


def _scene(args: argparse.Namespace) -> tuple[str, tuple[Path, ...]]:
    """The scene name the arm starts in and its nodes' scenes directories: `--scene FILE` is
    copied into <logs>/scenes/ (searched first) and named by its stem; a bad scene raises
    `SceneError` on one line before anything starts."""
    from sim_backend.scenes import scenes_dirs_from_env, service_scenes

    dirs = tuple(Path(d).resolve() for d in args.scenes_dir) if args.scenes_dir else None
    names, catalog = service_scenes(
        [args.scene or "clutter"], dirs or scenes_dirs_from_env(), Path(args.logs) / "scenes"
    )
    return names[0], catalog.dirs


# StackSpec fields and the `hyreach serve` flags that set them, for error messages
SPEC_FLAGS = {
    "hub_port": "--hub-port",
    "http_port": "--port",
    "api_key": "--api-key (or HYREACH_API_KEY)",
    "db_path": "--db",
    "perception": "--perception",
    "planning": "--planning",
    "control": "--control",
    "log_dir": "--logs",
    "max_restarts": "--max-restarts",
    "restart_window_s": "--restart-window",
    "threads": "--threads",
}


def _spec(**fields: Any) -> Any:
    """The `StackSpec` of these fields; a value it refuses is a `ConfigError` naming the flag
    (one line, not a validation traceback)."""
    from pydantic import ValidationError

    from hyreach.errors import ConfigError
    from server.stack import StackSpec

    try:
        return StackSpec(**fields)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = str(err["loc"][0]) if err["loc"] else ""
        flag = SPEC_FLAGS.get(field, field)
        got = "" if field == "api_key" else f" (got {err.get('input')!r})"  # never echo a key
        raise ConfigError(f"{flag}: {err['msg']}{got}") from None


def cmd_serve(args: argparse.Namespace) -> int:
    from server.stack import Stack
    from workers.runtime.logs import configure_logging

    scene, scenes_dirs = _scene(args)
    key = args.api_key or os.environ.get("HYREACH_API_KEY") or secrets.token_urlsafe(24)
    spec = _spec(
        hub_port=args.hub_port,
        http_port=args.port,
        api_key=key,
        db_path=Path(args.db),
        scene=scene,
        scenes_dirs=scenes_dirs,
        backend=args.backend,
        planning=args.planning,
        control=args.control,
        perception=args.perception,
        log_dir=Path(args.logs),
        expose_truth=args.expose_truth,
        max_restarts=args.max_restarts,
        restart_window_s=args.restart_window,
        threads=args.threads,
    )
    # the supervisor's own events; its stderr keeps only the one-line reports
    (spec.log_dir / "serve.jsonl").unlink(missing_ok=True)  # every log starts with the stack
    configure_logging("serve", log_file=spec.log_dir / "serve.jsonl", console=False)
    stack = Stack(spec)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        stack.start()
        live = stack.wait_ready(args.ready_timeout)
        if not args.reach:  # a one-shot demo leaves a running `hyreach serve` reachable
            _write_state(spec.url, key)
        print(
            json.dumps(
                {
                    "gateway": spec.url,
                    "zenoh": spec.endpoint,
                    "workers": live,
                    "api_key_file": str(STATE_FILE),
                    "logs": str(spec.log_dir),
                }
            ),
            file=sys.stderr if args.reach else sys.stdout,
            flush=True,
        )
        if args.reach:
            ns = argparse.Namespace(
                **{
                    **vars(args),
                    "text": args.reach,
                    "url": spec.url,
                    "api_key": key,
                    "follow": True,
                    "scene": scene,
                }
            )
            summary = _reach_in_thread(ns, stack, stop)
            if summary is None:
                return 130  # interrupted
            if args.json:
                print(json.dumps(summary, indent=2))
            else:
                _print_summary(summary)
            return 0 if summary.get("state") == "DONE" else 1
        _supervise(stack, stop)
        return 0
    finally:
        stack.stop()
        print("hyreach serve: stopped", file=sys.stderr, flush=True)


def add_parsers(sub: Any) -> None:
    s = sub.add_parser("serve", help="run the gateway, one worker of each kind and a simulated arm")
    s.add_argument("--port", type=int, default=8000, help="gateway HTTP port (127.0.0.1)")
    s.add_argument("--hub-port", type=int, default=7447, help="zenoh hub port (127.0.0.1)")
    s.add_argument("--api-key", default=None, help="default: HYREACH_API_KEY or a random one")
    s.add_argument("--db", default="out/gateway/hyreach.db", help="job store (SQLite)")
    s.add_argument("--backend", choices=("pybullet", "rigid-only"), default="pybullet")
    s.add_argument("--planning", type=int, default=1, help="planning workers")
    s.add_argument("--control", type=int, default=1, help="control workers")
    s.add_argument("--perception", type=int, default=1, help="perception workers")
    s.add_argument("--logs", default="out/serve", help="each process's log")
    s.add_argument(
        "--expose-truth",
        action="store_true",
        help="evaluation only: the arm also serves the simulator-truth verb (for scoring)",
    )
    s.add_argument("--ready-timeout", type=float, default=180.0, help="s")
    s.add_argument(
        "--max-restarts",
        type=int,
        default=3,
        help="restarts of one dead child within --restart-window; one more death stops the stack",
    )
    s.add_argument("--restart-window", type=float, default=60.0, help="s")
    s.add_argument(
        "--threads",
        type=int,
        default=1,
        help="math-library threads per child process (BLAS, OpenMP, torch); default 1: the "
        "children share the cores (OPENBLAS_NUM_THREADS etc. set in the environment win)",
    )
    s.add_argument("--reach", default=None, metavar="TEXT", help="run this reach, print, stop")
    s.add_argument(
        "--scenes-dir",
        action="append",
        default=None,
        metavar="DIR",
        help="the arm resolves the scene files here by name (their stem; repeatable; default "
        "HYREACH_SCENES_DIR)",
    )
    add_reach_arguments(s)
    s.set_defaults(func=cmd_serve)

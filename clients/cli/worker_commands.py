"""`hyreach worker KIND` and `hyreach zenoh-hub`: run HyReach processes on zenoh. Each logs
JSON lines (`workers.runtime.logs`): to `$HYREACH_LOG_DIR/<kind>-<id>.jsonl` (the hub:
`hub.jsonl`) when that is set, else to stderr."""

from __future__ import annotations

import argparse
import json
import logging
import signal
import socket
import threading
import time
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sim_backend.scenes import SceneCatalog


def _settings(args: argparse.Namespace) -> Any:
    """Zenoh settings from the flags; listening: `--listen`, else `HYREACH_ZENOH__LISTEN`, else
    127.0.0.1 only; credentials from the environment (`HYREACH_ZENOH__USER`, ...)."""
    from workers.runtime.session import ZenohSettings, auth_from_env, listen_from_env

    connect = tuple(args.connect) if args.connect else ZenohSettings().connect
    listen = tuple(args.listen) if args.listen else listen_from_env()
    return ZenohSettings(mode=args.mode, connect=connect, listen=listen, **auth_from_env())


def _wait_for_signal() -> None:
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    done.wait()


def _backend_config(args: argparse.Namespace) -> Any:
    """The backend to build: a type name, or the hardware rig's config file (`--config`)."""
    if args.backend != "hardware":
        if args.config is not None:
            raise SystemExit("--config is only read with --backend hardware")
        return args.backend
    if args.config is None:
        raise SystemExit("--backend hardware needs --config FILE (see docs/HARDWARE.md)")
    from sim_backend.hardware.settings import load_hardware_config

    return load_hardware_config(args.config)


def scene_catalog(dirs: list[str] | None) -> SceneCatalog:
    """The scene names an arm node serves: the `--scenes-dir` directories, else
    `HYREACH_SCENES_DIR`'s, then the built-ins (`sim_backend.scenes.SceneCatalog`)."""
    from pathlib import Path

    from sim_backend.scenes import SceneCatalog, scenes_dirs_from_env

    found = tuple(Path(d).resolve() for d in dirs) if dirs else scenes_dirs_from_env()
    return SceneCatalog(found)


def cmd_worker(args: argparse.Namespace) -> int:
    from workers.runtime.logs import configure_logging
    from workers.runtime.session import open_session

    backend_config = _backend_config(args) if args.kind == "arm" else args.backend
    if args.expose_truth and args.kind != "arm":
        raise SystemExit("--expose-truth is an arm option")
    scenes = scene_catalog(args.scenes_dir) if args.kind == "arm" else None
    worker_id = args.id or f"{socket.gethostname()}-{args.kind}"
    configure_logging(args.kind, worker_id)
    from workers.runtime import logs
    from workers.runtime.warmup import WARMERS, warm

    if (
        args.kind in WARMERS
    ):  # its kernels compiled (or loaded from numba's cache) before it is live
        seconds = round(warm(args.kind), 2)
        logs.event(logging.getLogger(__name__), "worker.warm", kind=args.kind, seconds=seconds)
    session = open_session(_settings(args))
    backend = None
    if args.kind == "planning":
        from workers.planning.worker import serve

        node = serve(session, worker_id)
    elif args.kind == "perception":
        from workers.perception.worker import serve as serve_perception

        node = serve_perception(session, worker_id)
    elif args.kind == "control":
        from workers.control.worker import serve as serve_control

        node = serve_control(session, worker_id)
    else:  # arm: serve a backend, reset in the scene first
        from sim_backend.factory import make_backend
        from workers.arm.node import serve_arm

        assert scenes is not None
        backend = make_backend(backend_config)
        backend.reset(scenes.load(args.scene), args.seed)
        node = serve_arm(session, worker_id, backend, expose_truth=args.expose_truth, scenes=scenes)
    print(
        json.dumps(
            {
                "worker": args.kind,
                "id": worker_id,
                "token": f"hyreach/workers/{args.kind}/{worker_id}",
            }
        ),
        flush=True,
    )
    try:
        _wait_for_signal()
    finally:
        node.close()
        if backend is not None:
            backend.close()
        session.close()
    return 0


def cmd_hub(args: argparse.Namespace) -> int:
    from workers.runtime import logs
    from workers.runtime.session import hub_settings, open_session

    logs.configure_logging("hub")
    log = logging.getLogger("hyreach.hub")
    session = open_session(hub_settings(args.listen))
    logs.event(log, "hub.up", listen=args.listen)
    print(json.dumps({"zenoh_hub": args.listen}), flush=True)
    try:
        _wait_for_signal()
    finally:
        session.close()
        logs.event(log, "hub.down", listen=args.listen)
    return 0


def cmd_live(args: argparse.Namespace) -> int:
    """Exit 0 when worker ID of KIND (any worker of KIND without an id) has its liveliness
    token up within `--timeout` s: a container health check. It asks until then: a session
    just opened often sees no token on its first query (the subscription's history arrives a
    few tens of ms later)."""
    from workers.runtime.client import WorkerClient
    from workers.runtime.session import open_session

    session = open_session(_settings(args))
    try:
        client = WorkerClient(session, args.kind)
        deadline = time.monotonic() + args.timeout
        while True:
            left = deadline - time.monotonic()
            live = client.live(timeout=min(1.0, max(0.1, left)))
            ok = args.id in live if args.id else bool(live)
            if ok or left <= 0:
                break
            time.sleep(0.1)
        client.close()
    finally:
        session.close()
    print(json.dumps({"kind": args.kind, "live": live, "ok": ok}))
    return 0 if ok else 1


def add_parsers(sub: Any) -> None:
    from workers.runtime.session import DEFAULT_HUB

    w = sub.add_parser("worker", help="run a worker on zenoh")
    w.add_argument(
        "kind", choices=("perception", "planning", "control", "arm"), help="which worker"
    )
    w.add_argument(
        "--backend",
        choices=("pybullet", "rigid-only", "planar", "hardware"),
        default="pybullet",
        help="arm: the backend to serve",
    )
    w.add_argument(
        "--config", default=None, help="arm: hardware rig config file (YAML/JSON, with hardware)"
    )
    w.add_argument(
        "--scene", default="open", help="arm: scene name or scene file to reset in first"
    )
    w.add_argument(
        "--scenes-dir",
        action="append",
        default=None,
        metavar="DIR",
        help="arm: `reset` also resolves the scene files here by name (their stem; repeatable, "
        "searched first; default HYREACH_SCENES_DIR, os.pathsep-separated)",
    )
    w.add_argument("--seed", type=int, default=0, help="arm: trial seed for the reset")
    w.add_argument(
        "--expose-truth",
        action="store_true",
        help="arm, evaluation only: also serve the simulator-truth verb `truth` for scoring",
    )
    w.add_argument("--id", default=None, help="worker id (default: HOST-KIND)")
    w.add_argument("--mode", choices=("peer", "client"), default="peer")
    w.add_argument(
        "--connect",
        action="append",
        default=None,
        help=f"zenoh endpoint to connect to (repeatable; default {DEFAULT_HUB})",
    )
    w.add_argument(
        "--listen",
        action="append",
        default=None,
        help="zenoh endpoint to listen on (repeatable; default HYREACH_ZENOH__LISTEN, else "
        "tcp/127.0.0.1:0: loopback only)",
    )
    w.set_defaults(func=cmd_worker)
    lv = sub.add_parser("live", help="exit 0 when a worker's liveliness token is up")
    lv.add_argument("kind", help="worker kind (perception, planning, control, arm)")
    lv.add_argument("id", nargs="?", default=None, help="worker id (default: any)")
    lv.add_argument("--timeout", type=float, default=3.0, help="s")
    lv.add_argument("--mode", choices=("peer", "client"), default="peer")
    lv.add_argument("--connect", action="append", default=None, help="zenoh endpoint")
    lv.add_argument("--listen", action="append", default=None, help=argparse.SUPPRESS)
    lv.set_defaults(func=cmd_live)
    h = sub.add_parser("zenoh-hub", help="the loopback hub the embedded peers connect to")
    h.add_argument("--listen", default=DEFAULT_HUB, help="endpoint to listen on")
    h.set_defaults(func=cmd_hub)

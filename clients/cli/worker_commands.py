"""`hyreach worker KIND` and `hyreach zenoh-hub`: run HyReach processes on zenoh."""

from __future__ import annotations

import argparse
import json
import signal
import socket
import threading
from typing import Any


def _settings(args: argparse.Namespace) -> Any:
    from workers.runtime.session import ZenohSettings

    connect = tuple(args.connect) if args.connect else ZenohSettings().connect
    return ZenohSettings(mode=args.mode, connect=connect, listen=tuple(args.listen or ()))


def _wait_for_signal() -> None:
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    done.wait()


def cmd_worker(args: argparse.Namespace) -> int:
    from workers.runtime.session import open_session

    session = open_session(_settings(args))
    worker_id = args.id or f"{socket.gethostname()}-{args.kind}"
    backend = None
    if args.kind == "planning":
        from workers.planning.worker import serve

        node = serve(session, worker_id)
    elif args.kind == "control":
        from workers.control.worker import serve as serve_control

        node = serve_control(session, worker_id)
    else:  # arm: serve a backend, reset in the scene first
        from sim_backend.factory import make_backend
        from workers.arm.node import serve_arm

        backend = make_backend(args.backend)
        backend.reset(args.scene, args.seed)
        node = serve_arm(session, worker_id, backend)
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
    from workers.runtime.session import hub_settings, open_session

    session = open_session(hub_settings(args.listen))
    print(json.dumps({"zenoh_hub": args.listen}), flush=True)
    try:
        _wait_for_signal()
    finally:
        session.close()
    return 0


def add_parsers(sub: Any) -> None:
    from workers.runtime.session import DEFAULT_HUB

    w = sub.add_parser("worker", help="run a worker on zenoh")
    w.add_argument("kind", choices=("planning", "control", "arm"), help="which worker")
    w.add_argument(
        "--backend",
        choices=("pybullet", "rigid-only", "planar"),
        default="pybullet",
        help="arm: the backend to serve",
    )
    w.add_argument("--scene", default="open", help="arm: built-in scene or scene file to reset in")
    w.add_argument("--seed", type=int, default=0, help="arm: trial seed for the reset")
    w.add_argument("--id", default=None, help="worker id (default: HOST-KIND)")
    w.add_argument("--mode", choices=("peer", "client"), default="peer")
    w.add_argument(
        "--connect",
        action="append",
        default=None,
        help=f"zenoh endpoint to connect to (repeatable; default {DEFAULT_HUB})",
    )
    w.add_argument("--listen", action="append", default=None, help="zenoh endpoint to listen on")
    w.set_defaults(func=cmd_worker)
    h = sub.add_parser("zenoh-hub", help="the loopback hub the embedded peers connect to")
    h.add_argument("--listen", default=DEFAULT_HUB, help="endpoint to listen on")
    h.set_defaults(func=cmd_hub)

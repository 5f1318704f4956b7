"""Run an emulated rig in its own process:

    python -m sim_backend.hardware.emulators --write-config rig.yaml

prints one JSON line (the config path and the devices) and serves until SIGINT/SIGTERM;
`hyreach worker arm --backend hardware --config rig.yaml` then drives it.
"""

from __future__ import annotations

import argparse
import json
import signal
import threading
from pathlib import Path

from sim_backend.hardware.emulators.rig import EmulatedRig


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sim_backend.hardware.emulators")
    parser.add_argument("--write-config", type=Path, required=True, help="config file to write")
    parser.add_argument("--joint-speed", type=float, default=1.0, help="safety.joint_speed rad/s")
    args = parser.parse_args(argv)
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    with EmulatedRig() as rig:
        path = rig.write_config(args.write_config, joint_speed=args.joint_speed)
        info = {
            "config": str(path),
            "ur": f"{rig.ur.host}:{rig.ur.port}",
            "regulator": rig.regulator.path,
            "tracker": rig.tracker.path,
            "camera": rig.camera_source,
        }
        print(json.dumps(info), flush=True)
        done.wait()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

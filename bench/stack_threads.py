"""Math-library threads per stack child (`server.stack.StackSpec.threads`, issue 20).

Every child of `hyreach serve` is its own process on the same cores. This measures the
perception worker's most common product, projecting a reconstruction into a view
(`workers.perception.fusion.project`, a (N, 3) cloud through a 3 x 3 rotation and the
intrinsics), in a fresh process per setting: with OpenBLAS/OpenMP at 1 thread and at the
machine's core count, alone and while `--load` other processes (one per core by default: the
other children computing at the same time) run the same projections with the same setting.
Median ms per projection.

    python -m bench.stack_threads [--quick] [--no-write] [--points N] [--repeats R]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

from bench.report import machine_line, write_section

PROBE = """
import json, sys, time
import numpy as np
from hyreach import DEFAULT_ARM
from hyreach.state import CameraView
from workers.perception.fusion import project
n, repeats = int(sys.argv[1]), int(sys.argv[2])  # repeats 0: project until killed
g = np.random.default_rng(0)
pts = np.array([0.8, 0.0, 0.1]) + g.normal(0, 0.2, (n, 3))
T = np.eye(4)
T[:3, :3] = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
T[:3, 3] = (0.5, 0.0, 0.3)
cam = DEFAULT_ARM.camera
view = CameraView(np.zeros((cam.height, cam.width, 3), np.uint8), T, cam.K, 0.0)
project(view, pts)
out = []
while repeats == 0:
    project(view, pts)
for _ in range(repeats):
    t0 = time.perf_counter()
    project(view, pts)
    out.append(1000 * (time.perf_counter() - t0))
print(json.dumps(out))
"""
VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def probe(threads: int, points: int, repeats: int) -> list[float]:
    """Projection times (ms) in a fresh interpreter with every variable at `threads`."""
    env = {**os.environ, **{v: str(threads) for v in VARIABLES}}
    run = subprocess.run(
        [sys.executable, "-c", PROBE, str(points), str(repeats)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return [float(x) for x in json.loads(run.stdout.strip().splitlines()[-1])]


def measure(points: int, repeats: int, load: int) -> dict[tuple[int, bool], float]:
    """Median ms per projection for (threads, loaded)."""
    cores = os.cpu_count() or 1
    out: dict[tuple[int, bool], float] = {}
    for loaded in (False, True):
        for threads in sorted({1, cores}):
            env = {**os.environ, **{v: str(threads) for v in VARIABLES}}
            others = [
                subprocess.Popen(
                    [sys.executable, "-c", PROBE, str(points), "0"],
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
                for _ in range(load if loaded else 0)
            ]
            try:
                time.sleep(2.0 if others else 0.0)  # past their imports
                out[threads, loaded] = statistics.median(probe(threads, points, repeats))
            finally:
                for p in others:
                    p.kill()
                    p.wait()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="small counts, for a smoke run")
    ap.add_argument("--no-write", action="store_true", help="print only")
    ap.add_argument("--points", type=int, default=77_545, help="cloud size (clutter's 16 views)")
    ap.add_argument("--repeats", type=int, default=40)
    ap.add_argument("--load", type=int, default=os.cpu_count() or 1, help="busy processes")
    args = ap.parse_args()
    repeats = 5 if args.quick else args.repeats
    res = measure(args.points, repeats, args.load)
    cores = os.cpu_count() or 1
    rows = [
        f"| {f'{args.load} others projecting' if loaded else 'alone'} | {threads} | {ms:.2f} |"
        for (threads, loaded), ms in sorted(res.items(), key=lambda kv: (kv[0][1], kv[0][0]))
    ]
    ratio = {loaded: res[cores, loaded] / res[1, loaded] for loaded in (False, True) if cores > 1}
    body = "\n".join(
        [
            "## Math-library threads per child",
            "",
            machine_line(),
            "",
            f"`python -m bench.stack_threads`: `fusion.project` of a {args.points:,}-point cloud",
            f"into a 320 x 240 view, median of {repeats} in a fresh process per setting, alone",
            f"and while {args.load} other processes on the {cores} cores run the same projections",
            "with the same setting (the other children of a stack, or an evaluation's second",
            "arm, computing at the same time).",
            "",
            "| run | threads | ms per projection |",
            "| --- | --- | --- |",
            *rows,
            "",
            *(
                [
                    f"{cores} threads against 1: {ratio[False]:.2f}x the time alone, "
                    f"{ratio[True]:.2f}x among the others. `hyreach serve` gives each child "
                    "one thread (`--threads`)."
                ]
                if ratio
                else []
            ),
        ]
    )
    print(body)
    if not args.no_write:
        write_section("stack-threads", body)


if __name__ == "__main__":
    main()

"""Simulator benchmarks: physics steps per second, settle time per actuation, render time per
tip-camera frame, and the CC model's tip error against the simulated segment.

    python -m bench.sim_bench [--quick] [--no-write]
"""

from __future__ import annotations

import time

import numpy as np

from bench.report import machine_line, pct, section_main
from sim_backend.calibration import calibrate
from sim_backend.config import PyBulletConfig
from sim_backend.pybullet.backend import PyBulletArm

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])
COMMAND = "python -m bench.sim_bench"


def physics_rate(arm: PyBulletArm, steps: int) -> tuple[float, float]:
    """(raw stepSimulation steps/s, steps/s inside actuate with the soft-segment torques)."""
    pb = arm.client
    t0 = time.perf_counter()
    for _ in range(steps):
        pb.stepSimulation()
    raw = steps / (time.perf_counter() - t0)
    arm.actuate(HOME)
    u = HOME.copy()
    u[6] = 80.0
    t0 = time.perf_counter()
    rep = arm.actuate(u)
    loop = rep.steps / (time.perf_counter() - t0)
    arm.actuate(HOME)
    return raw, loop


def settle_times(arm: PyBulletArm, n: int, seed: int) -> tuple[list[float], list[float], int]:
    """Sim and wall seconds to settle for `n` random actuations near home; count not settled."""
    rng = np.random.default_rng(seed)
    sim, wall, unsettled = [], [], 0
    for _ in range(n):
        u = HOME.copy()
        u[:6] += rng.uniform(-0.35, 0.35, 6)
        u[6:] = rng.uniform(0, 100, 3)
        t0 = time.perf_counter()
        rep = arm.actuate(u)
        wall.append(time.perf_counter() - t0)
        sim.append(rep.sim_time)
        unsettled += int(not rep.settled)
    arm.actuate(HOME)
    return sim, wall, unsettled


def render_times(arm: PyBulletArm, n: int) -> list[float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        arm.capture()
        out.append(time.perf_counter() - t0)
    return out


def run(quick: bool) -> str:
    n_act, n_render, steps = (10, 10, 2000) if quick else (60, 50, 20000)
    rows_render = []
    with PyBulletArm(PyBulletConfig()) as arm:
        for scene in ("open", "obstacle", "clutter", "holes"):
            arm.reset(scene, 0)
            rows_render.append((scene, render_times(arm, n_render)))
        arm.reset("clutter", 0)
        raw, loop = physics_rate(arm, steps)
        sim, wall, unsettled = settle_times(arm, n_act, seed=1)
        cal = calibrate(arm, levels=3 if quick else 5, n_poses=1 if quick else 4)
    dt = arm.config.time_step
    lines = [
        "## Simulator (issue 2)",
        "",
        machine_line(),
        "",
        f"Command: `{COMMAND}`{' --quick' if quick else ''} (PyBullet hybrid arm, DIRECT mode, "
        f"time step {dt * 1000:.0f} ms, soft segment of {arm.config.soft.n_links} links).",
        "",
        "| figure | median | p95 | note |",
        "| --- | --- | --- | --- |",
        f"| physics steps per second, raw `stepSimulation` (clutter scene) | {raw:,.0f} | | "
        "the peer: PyBullet alone |",
        f"| physics steps per second inside `actuate` (soft torques, settle check) | {loop:,.0f} |"
        " | "
        f"{loop / raw:.2f}x the raw rate |",
        f"| settle time per actuation, simulated s | {np.median(sim):.2f} | {pct(sim, 95):.2f} | "
        f"{n_act} random moves near home, {unsettled} hit the step budget |",
        f"| settle time per actuation, wall s | {np.median(wall):.3f} | {pct(wall, 95):.3f} | "
        f"{np.median(sim) / np.median(wall):.1f}x real time |",
    ]
    for scene, times in rows_render:
        lines.append(
            f"| render time per 320x240 tip frame, {scene}, ms | {np.median(times) * 1000:.1f} | "
            f"{pct(times, 95) * 1000:.1f} | TinyRenderer with shadows, {n_render} frames |"
        )
    lines += [
        f"| CC model tip error vs simulation, hanging pose, cm | {cal.hanging.median_cm:.2f} | "
        f"{cal.hanging.p95_cm:.2f} | {cal.hanging.n} pressure triples, "
        f"max {cal.hanging.max_cm:.2f} |",
        f"| CC model tip error vs simulation, working poses, cm | {cal.working.median_cm:.2f} | "
        f"{cal.working.p95_cm:.2f} | {cal.n_poses} poses x {cal.levels}^3 pressures, gravity sag "
        f"included, max {cal.working.max_cm:.2f} |",
        "",
        "Fitted pressure -> curvature map (`hyreach sim calibrate`): kappa = "
        + " + ".join(f"{c:.3f} m^{k + 1}" for k, c in enumerate(cal.fit.coeffs))
        + f" (1/m; m = net bending pressure / p_max), fit residual {cal.fit.rms:.3f} 1/m.",
        "The CC error is the model error the planner lives with: the simulated segment sags "
        "under gravity and its alternating-axis joints stiffen non-linearly, as hardware does.",
    ]
    return "\n".join(lines)


def main() -> None:
    section_main("sim", __doc__, run)


if __name__ == "__main__":
    main()

"""The evaluation's figures (matplotlib, PNG): success per method and scene with 95% Wilson
intervals, error distributions, tip-camera strips (start, two along the path, end) and a
third-person picture of a trial's path."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from bench.eval.records import TrialRecord
from bench.eval.service import trial_dir
from bench.eval.tables import Cells

FRAMES = ("tip_start.png", "tip_mid1.png", "tip_mid2.png", "tip_end.png")


def success_plot(c: Cells, path: Path) -> Path:
    """Grouped bars: SR@2cm (solid) and SR@Touch (hatched) per scene, one colour per method."""
    fig, ax = plt.subplots(figsize=(7.5, 3.2), dpi=110)
    width = 0.8 / max(1, 2 * len(c.methods))
    x = np.arange(len(c.scenes))
    for i, m in enumerate(c.methods):
        for j, (label, hatch) in enumerate((("SR@2cm", ""), ("SR@Touch", "//"))):
            ps, lo, hi = [], [], []
            for s in c.scenes:
                r = c.rates(c.get(m, s))[j]
                ps.append(r.p if r.n else 0.0)
                lo.append(r.p - r.lo if r.n else 0.0)
                hi.append(r.hi - r.p if r.n else 0.0)
            pos = x - 0.4 + width * (2 * i + j + 0.5)
            ax.bar(pos, ps, width, yerr=[lo, hi], capsize=2, hatch=hatch, color=f"C{i}",
                   edgecolor="k", linewidth=0.4, label=f"{m} {label}")  # fmt: skip
    ax.set_xticks(x, c.scenes)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate")
    ax.legend(fontsize=7, ncol=2, loc="upper right")
    ax.set_title("Success per scene (95% Wilson intervals)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def error_plot(c: Cells, path: Path) -> Path:
    """Trans. Err (cm, log scale) of every scored trial per scene and method, Init. Delta grey."""
    fig, ax = plt.subplots(figsize=(7.5, 3.2), dpi=110)
    n = max(1, len(c.methods))
    for si, s in enumerate(c.scenes):
        for mi, m in enumerate(c.methods):
            rs = c.scored(c.get(m, s))
            e = [max(0.05, r.trans_err_cm) for r in rs if r.trans_err_cm is not None]
            d = [r.init_delta_cm for r in rs if r.init_delta_cm is not None]
            xpos = si + (mi - (n - 1) / 2) * 0.8 / n
            jitter = np.linspace(-0.05, 0.05, len(e))
            ax.scatter(xpos + np.asarray(jitter), e, s=14, color=f"C{mi}",
                       label=m if si == 0 else None)  # fmt: skip
            if d:
                ax.scatter([xpos], [np.mean(d)], marker="_", s=120, color="0.5",
                           label="Init. Delta (mean)" if si == 0 and mi == 0 else None)  # fmt: skip
    ax.axhline(2.0, color="k", lw=0.6, ls="--")
    ax.text(len(c.scenes) - 0.5, 2.1, "2 cm", fontsize=7, ha="right")
    ax.set_yscale("log")
    ax.set_xticks(range(len(c.scenes)), c.scenes)
    ax.set_ylabel("tip to goal surface (cm)")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("Final translation error per trial (truth)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def strip_plot(records: list[TrialRecord], out: Path, path: Path) -> Path | None:
    """One row per trial: its tip-camera frames start, along the path (2), end."""
    rows = []
    for r in records:
        d = trial_dir(out, r.key)
        frames = [d / f for f in FRAMES]
        if (d / FRAMES[0]).exists() and (d / FRAMES[-1]).exists():
            rows.append((r, frames))
    if not rows:
        return None
    fig, axes = plt.subplots(len(rows), 4, figsize=(8, 1.6 * len(rows) + 0.3), dpi=110,
                             squeeze=False)  # fmt: skip
    for (r, frames), row in zip(rows, axes, strict=True):
        for k, (f, ax) in enumerate(zip(frames, row, strict=True)):
            ax.set_axis_off()
            if f.exists():
                ax.imshow(plt.imread(f))
            if k == 0:
                ax.set_title(f"{r.scene} '{r.goal_phrase}'", fontsize=7, loc="left")
            if k == 3:
                ok = "SR@2cm" if r.sr_2cm else ("touch" if r.sr_touch else "miss")
                ax.set_title(f"end: {r.trans_err_cm} cm, {ok}", fontsize=7, loc="left")
    fig.suptitle("Tip camera: start, along the path (2), end", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def path_picture(r: TrialRecord, out: Path, path: Path) -> Path | None:
    """Third-person render of the trial's scene instance, the arm replayed to its final joint
    readings and pressures, with the planned tip path (yellow) and the true final tip (green
    dot) from its events; None without a plan event."""
    import cv2

    from sim_backend.pybullet.backend import PyBulletArm
    from sim_backend.pybullet.snapshot import project_observer, third_person_rgb, write_png

    ev = trial_dir(out, r.key) / "events.jsonl"
    if not ev.exists():
        return None
    events = [json.loads(x) for x in ev.read_text().splitlines()]
    plans = [e["data"] for e in events if e["type"] == "plan"]
    ends = [e["data"] for e in events if e["type"] == "score" and e["data"].get("phase") == "end"]
    if not plans:
        return None
    with PyBulletArm() as arm:
        arm.reset(r.scene, r.scene_seed)
        u_end = ends[-1].get("actuation") if ends else None
        if u_end:  # the arm at the joint readings and pressures it ended with
            arm.actuate(np.asarray(u_end, float))
        img = cv2.cvtColor(third_person_rgb(arm), cv2.COLOR_RGB2BGR)
    tips = np.asarray(plans[-1]["tip_positions_m"], float)
    px = project_observer(tips).astype(np.int32)
    cv2.polylines(img, [px.reshape(-1, 1, 2)], False, (0, 220, 255), 2, cv2.LINE_AA)
    if ends and ends[-1].get("tip_position_m"):
        p = project_observer(np.asarray(ends[-1]["tip_position_m"], float)).astype(int)
        cv2.circle(img, (int(p[0]), int(p[1])), 5, (40, 200, 40), -1)
    cv2.putText(img, f"{r.key} '{r.goal_phrase}' {r.state}", (8, 20),
                cv2.FONT_HERSHEY_SIMPLEX, 0.5, (20, 20, 20), 1)  # fmt: skip
    return write_png(path, cv2.cvtColor(img, cv2.COLOR_BGR2RGB))

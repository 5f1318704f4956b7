"""Reach speed, today's code against a baseline commit, in one run (issue 20).

Two embedded stacks run side by side on loopback, one from a temporary git worktree of the
baseline commit (default 8a36749, where issue 20 was measured) and one from this checkout;
each runs the same reaches, interleaved (one reach at a time on the whole machine): 2 per
built-in scene on the development split's scene seeds (1000, 1001), the goal drawn by the
evaluation's rule (`bench.eval.trials.draw_goal`) and named "the <object>", default options,
scored from the simulator's truth (`score_object`), after one unmeasured warm-up reach per stack
(each tree's numba kernels compile on first use). Per reach: the wall time from `POST /reach`
to the final event, its stage times, SR@2cm; for this checkout also the service's own time
profile (`ReachResult.profile_s`: every section split into worker calls, the arm's calls, the
workers' inner timings and the rest). Writes out/bench/reach_speed.json and the section
"reach-speed" of docs/BENCHMARKS.md.

    python -m bench.reach_speed [--baseline 8a36749] [--seeds 1000,1001] [--scenes ...]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx

from bench.eval.trials import draw_goal
from bench.report import machine_line, write_section

ROOT = Path(__file__).resolve().parents[1]
KEY = "bench-reach-speed-key"
SCENES = ("open", "obstacle", "clutter", "holes")
TERMINAL = ("DONE", "FAILED", "CANCELLED")


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def worktree(commit: str, where: Path) -> Path:
    """A detached worktree of `commit` at `where`, sharing this checkout's virtual
    environment (its interpreter and packages; the code is the worktree's)."""
    if not where.exists():
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", "-f", str(where), commit],
            check=True,
            capture_output=True,
        )
    venv = where / ".venv"
    if not venv.exists():
        venv.symlink_to(ROOT / ".venv")
    return where


@dataclass
class Served:
    """One stack: `hyreach serve` (no reach) started in `tree`, its gateway at `url`."""

    name: str
    tree: Path
    url: str
    proc: subprocess.Popen[bytes]

    @classmethod
    def start(cls, name: str, tree: Path, tmp: Path) -> Served:
        port, hub = _port(), _port()
        logs = tmp / name
        logs.mkdir(parents=True, exist_ok=True)
        cmd = [
            sys.executable,
            "-m",
            "clients.cli.main",
            "serve",
            "--port",
            str(port),
            "--hub-port",
            str(hub),
            "--api-key",
            KEY,
            "--db",
            str(logs / "jobs.db"),
            "--logs",
            str(logs / "logs"),
            "--expose-truth",
        ]
        env = {**os.environ, "PYTHONPATH": str(tree)}  # the tree's code, not this checkout's
        out = (logs / "serve.log").open("wb")
        proc = subprocess.Popen(cmd, cwd=tree, env=env, stdout=out, stderr=subprocess.STDOUT)
        served = cls(name, tree, f"http://127.0.0.1:{port}", proc)
        served.wait_ready(300)
        return served

    def wait_ready(self, timeout: float) -> None:
        t0 = time.time()
        while time.time() - t0 < timeout:
            if self.proc.poll() is not None:
                raise RuntimeError(f"{self.name}: hyreach serve exited ({self.proc.returncode})")
            try:
                if httpx.get(self.url + "/readyz", timeout=2).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(1.0)
        raise TimeoutError(f"{self.name}: not ready within {timeout} s")

    def reach(self, scene: str, seed: int) -> dict[str, Any]:
        """One reach to its end: wall time (s), state, truth score, stage times, profile."""
        obj, _ = draw_goal(scene, seed)
        body = {
            "goal": f"the {obj}",
            "scene": scene,
            "seed": seed,
            "options": {"score_object": obj},
        }
        with httpx.Client(base_url=self.url, headers={"X-API-Key": KEY}, timeout=30) as http:
            t0 = time.perf_counter()
            r = http.post("/reach", json=body)
            r.raise_for_status()
            job = r.json()["id"]
            while True:
                got = http.get(f"/reach/{job}").json()
                if got["state"] in TERMINAL:
                    break
                if time.perf_counter() - t0 > 900:
                    raise TimeoutError(f"{self.name}: reach {job} did not end in 900 s")
                time.sleep(0.25)
            wall = time.perf_counter() - t0
        result = got.get("result") or {}
        return {
            "version": self.name,
            "scene": scene,
            "seed": seed,
            "goal": body["goal"],
            "job": job,
            "state": got["state"],
            "reason": got.get("reason", ""),
            "wall_s": round(wall, 2),
            "sr_2cm": bool(result.get("sr_2cm")),
            "trans_err_cm": result.get("trans_err_cm"),
            "timings_s": result.get("timings_s", {}),
            "profile_s": result.get("profile_s", {}),
        }

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)  # `hyreach serve` stops its children on ^C
            try:
                self.proc.wait(60)
            except subprocess.TimeoutExpired:
                self.proc.kill()


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def report(records: list[dict[str, Any]], baseline: str, head: str, cmd: str) -> str:
    """The section: wall time per scene side by side, then this checkout's profile."""
    rows = []
    scenes = [s for s in SCENES if any(r["scene"] == s for r in records)]
    for scene in scenes:
        old = [r for r in records if r["scene"] == scene and r["version"] == "baseline"]
        new = [r for r in records if r["scene"] == scene and r["version"] == "head"]
        mo, mn = _median([r["wall_s"] for r in old]), _median([r["wall_s"] for r in new])
        rows.append(
            f"| {scene} | {mo:.1f} | {mn:.1f} | {mo / mn:.2f}x | "
            f"{sum(r['sr_2cm'] for r in old)}/{len(old)} | "
            f"{sum(r['sr_2cm'] for r in new)}/{len(new)} |"
        )
    mine = [r for r in records if r["version"] == "head"]
    sections: dict[str, list[float]] = {}
    parts: dict[str, dict[str, list[float]]] = {}
    for r in mine:
        for name, secs in r["timings_s"].items():
            sections.setdefault(name, []).append(secs)
        for name, split in r["profile_s"].items():
            for part, secs in split.items():
                parts.setdefault(name, {}).setdefault(part, []).append(secs)
    n = len(mine)
    prof = []
    for name, secs in sorted(sections.items(), key=lambda kv: -sum(kv[1])):
        if name == "total":
            continue
        split = parts.get(name, {})
        top = sorted(split.items(), key=lambda kv: -sum(kv[1]) / n)[:5]
        text = ", ".join(f"{p} {sum(v) / n:.2f}" for p, v in top)
        prof.append(f"| {name} | {sum(secs) / n:.2f} | {text} |")
    misses = [
        f"- {r['version']} {r['scene']} seed {r['seed']}: {r['state']} {r['reason'][:120]}"
        for r in records
        if not r["sr_2cm"]
    ]
    return f"""## Reach speed: this checkout against {baseline} (issue 20)

{machine_line()}

`{cmd}`: the same reaches through two embedded stacks in one run, one from a worktree of
{baseline} and one from this checkout ({head}), interleaved one reach at a time; 2 per scene on
the development split's scene seeds, "the <goal object>", default options. Wall time is `POST
/reach` to the final event (s, median per scene); SR@2cm from the simulator's truth.

| scene | {baseline} wall s | now wall s | speed-up | {baseline} SR@2cm | now SR@2cm |
| --- | --- | --- | --- | --- | --- |
{chr(10).join(rows)}

Where this checkout's time goes (`ReachResult.profile_s`, mean s per reach over {n} reaches;
`call.*` a worker call's wall time at the gateway, `worker.*` the worker's own split of it,
`arm.*` the arm node's calls, `other` the gateway's own work):

| section | s | largest parts (s) |
| --- | --- | --- |
{chr(10).join(prof)}

Misses: {len(misses)}
{chr(10).join(misses)}
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--baseline", default="8a36749")
    ap.add_argument("--seeds", default="1000,1001", help="scene seeds, comma-separated")
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--out", default="out/bench/reach_speed.json")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",") if s]
    scenes = [s for s in args.scenes.split(",") if s]
    head = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    tmp = Path(tempfile.mkdtemp(prefix="hyreach-speed-"))
    base_tree = worktree(args.baseline, Path(tempfile.gettempdir()) / f"hyreach-{args.baseline}")
    stacks = [Served.start("baseline", base_tree, tmp), Served.start("head", ROOT, tmp)]
    records: list[dict[str, Any]] = []
    try:
        for st in stacks:  # compiles what each tree compiles on first use; not measured
            warm = st.reach("open", 0)
            print(f"{st.name:8s} warm-up: {warm['state']} {warm['wall_s']:.1f} s", flush=True)
        for scene in scenes:
            for seed in seeds:
                for st in stacks:
                    rec = st.reach(scene, seed)
                    records.append(rec)
                    print(
                        f"{st.name:8s} {scene:8s} {seed}: {rec['state']:9s} "
                        f"{rec['wall_s']:6.1f} s sr_2cm={rec['sr_2cm']}",
                        flush=True,
                    )
    finally:
        for st in stacks:
            st.stop()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(records, indent=1))
    cmd = "python -m bench.reach_speed" + (
        f" --baseline {args.baseline}" if args.baseline != "8a36749" else ""
    )
    body = report(records, args.baseline, head, cmd)
    print(body)
    if not args.no_write:
        write_section("reach-speed", body)


if __name__ == "__main__":
    main()

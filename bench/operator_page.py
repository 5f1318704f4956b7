"""The operator page's replay: how long a finished job takes to paint when opened by its
address (`/#job=ID`), in headless Chromium against a whole embedded stack on loopback.

One reach in `open` is run first; then the job's address is opened `--loads` times, each in a
fresh browser context. Each load's times come from the page's own performance marks
(milliseconds since navigation start): `module` (the page's script runs), `job` (the job
read), `final` (every event replayed, the result shown), `first-paint` (the frame with the
replay on screen), `webgl-ready` (three.js loaded and the WebGL context made), `scene-drawn`,
`painted` (the frame after the 3-D view was drawn). Writes the section "operator-page" of
docs/BENCHMARKS.md.

    python -m bench.operator_page [--loads 15] [--no-write]
"""

from __future__ import annotations

import argparse
import socket
import statistics
import tempfile
import time
from pathlib import Path

import httpx
from playwright.sync_api import sync_playwright

from bench.report import machine_line, write_section
from clients.web.browser import launch, wait_js
from server.stack import Stack, StackSpec

KEY = "bench-operator-page-key"
MARKS = ("module", "job", "final", "first-paint", "webgl-ready", "scene-drawn", "painted")


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _reach(url: str) -> str:
    """One reach in `open`, to its end; its job id."""
    with httpx.Client(base_url=url, headers={"X-API-Key": KEY}, timeout=20) as http:
        job = http.post("/reach", json={"goal": "the red apple", "scene": "open"}).json()["id"]
        t0 = time.time()
        while http.get(f"/reach/{job}").json()["state"] not in ("DONE", "FAILED", "CANCELLED"):
            if time.time() - t0 > 600:
                raise TimeoutError("the reach did not end within 600 s")
            time.sleep(1.0)
    return str(job)


def measure(url: str, job: str, loads: int) -> dict[str, list[float]]:
    """Each mark's time (ms since navigation start) over `loads` openings of the job's
    address, each in a fresh browser context (nothing cached: as a link opened in a new
    tab), the key already in the tab's session storage as after a sign-in."""
    out: dict[str, list[float]] = {m: [] for m in MARKS}
    with sync_playwright() as pw:
        browser = launch(pw)
        for _ in range(loads):
            ctx = browser.new_context(viewport={"width": 1280, "height": 800})
            ctx.add_init_script(f"sessionStorage.setItem('hyreach.apiKey', {KEY!r})")
            page = ctx.new_page()
            page.goto(f"{url}/#job={job}")
            wait_js(page, "window.hyreachPage.replayPaintedMs !== undefined", 30)
            marks = page.evaluate(
                "() => Object.fromEntries(performance.getEntriesByType('mark')"
                ".map(m => [m.name, m.startTime]))"
            )
            for m in MARKS:
                out[m].append(float(marks[f"hyreach:{m}"]))
            ctx.close()
        browser.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--loads", type=int, default=15)
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="hyreach-page-"))
    spec = StackSpec(
        hub_port=_port(),
        http_port=_port(),
        api_key=KEY,
        db_path=tmp / "jobs.db",
        scene="open",
        log_dir=tmp / "logs",
    )
    with Stack(spec) as st:
        st.wait_ready(150)
        job = _reach(spec.url)
        times = measure(spec.url, job, args.loads)
    rows = "\n".join(
        f"| {m} | {statistics.median(v):.0f} | {min(v):.0f} | {max(v):.0f} |"
        for m, v in times.items()
    )
    body = f"""## Operator page: a finished job's replay (issue 19)

{machine_line()}

`python -m bench.operator_page --loads {args.loads}`: one reach in `open` through an embedded
stack, then its address `/#job=ID` opened {args.loads} times in headless Debian Chromium, each
in a fresh context (nothing cached), the key in session storage. WebGL runs in software here
(SwiftShader): `webgl-ready` and `scene-drawn` are what a GPU makes short. Milliseconds from
navigation start to the page's marks: `first-paint` = the frame with the replayed timeline,
events and result on screen; `painted` = the frame after the 3-D view (point cloud, voxels,
backbone, paths) was drawn too.

| mark | median | min | max |
| --- | --- | --- | --- |
{rows}
"""
    print(body)
    if not args.no_write:
        write_section("operator-page", body)


if __name__ == "__main__":
    main()

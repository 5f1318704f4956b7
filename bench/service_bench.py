"""The service through its front door (issue 6): end-to-end reach wall time per scene with the
stage breakdown and WebSocket event delivery latency (a `hyreach serve`-like stack), gateway
latency under 100 concurrent clients, and planning throughput with 1 vs 2 planning workers.

    python -m bench.service_bench [--quick] [--no-write] [--oracle-perception]

`--oracle-perception` replaces the perception worker with the oracle perception worker (an ablation)
(bench/oracle_perception.py): the figures then measure the service, planning and control,
not reconstruction; the section says which was used."""

from __future__ import annotations

import argparse
import asyncio
import json
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from pathlib import Path

import httpx
import numpy as np
from websockets.asyncio.client import connect

from bench.report import machine_line, pct, write_section
from server.fleet import NEEDED
from server.stack import Stack, StackSpec
from workers.runtime.node import token_key
from workers.runtime.session import ZenohSettings, open_session

KEY = "bench-key-0123456789"
H = {"X-API-Key": KEY}


def _port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _spec(tmp: Path, scene: str, perception: int, planning: int = 1) -> StackSpec:
    return StackSpec(
        hub_port=_port(),
        http_port=_port(),
        api_key=KEY,
        db_path=tmp / f"{scene}.db",
        scene=scene,
        perception=perception,
        planning=planning,
        control=1,
        log_dir=tmp / "logs",
    )


async def _follow(url: str, job: str) -> tuple[list[dict], list[float]]:
    """All events of the job and, for those that arrived live, publish-to-receive latency."""
    events, lat = [], []
    ws_url = url.replace("http", "ws") + f"/reach/{job}/events"
    async with connect(ws_url, additional_headers=H) as ws:
        t_open = time.time()
        async for text in ws:
            ev = json.loads(text)
            now = time.time()
            events.append(ev)
            if ev["time"] > t_open:
                lat.append(now - ev["time"])
            if ev["type"] == "final":
                break
    return events, lat


def reach_bench(scenes: list[str], trials: int, truth: bool, tmp: Path) -> tuple[str, list[float]]:
    rows, all_lat = [], []
    for scene in scenes:
        spec = _spec(tmp, scene, perception=0 if truth else 1)
        with Stack(spec) as st:
            node = session = None
            if truth:
                from bench.oracle_perception import serve_truth_perception
                from workers.runtime.session import ZenohSettings, open_session

                session = open_session(ZenohSettings(connect=(spec.endpoint,)))
                node = serve_truth_perception(session, "truth", scene)
            st.wait_ready(180)
            for trial in range(trials):
                seed = 0 if truth else trial  # the truth worker knows seed 0's scene only
                t0 = time.perf_counter()
                r = httpx.post(
                    f"{spec.url}/reach",
                    headers=H,
                    timeout=30,
                    json={"goal": "the red apple", "scene": scene, "seed": seed},
                )
                events, lat = asyncio.run(_follow(spec.url, r.json()["id"]))
                wall = time.perf_counter() - t0
                all_lat += lat
                final = events[-1]["data"]
                res = final.get("result") or {}
                t = res.get("timings_s", {})
                rows.append(
                    (
                        scene,
                        seed,
                        final["state"],
                        final["reason"][:60],
                        wall,
                        t,
                        res.get("tip_error_m"),
                    )
                )
            if node is not None:
                node.close()
                session.close()  # type: ignore[union-attr]
    lines = [
        "| scene | seed | state | wall (s) | reset | exploring | reconstructing | detecting "
        "| planning | executing | tip error (cm) |",
        "|" + " --- |" * 11,
    ]
    for scene, seed, state, reason, wall, t, err in rows:

        def f(k: str, t: dict[str, float] = t) -> str:
            return f"{t[k]:.2f}" if k in t else "-"

        e = f"{err * 100:.2f}" if err is not None else "-"
        label = state if not reason else f"{state} ({reason})"
        lines.append(
            f"| {scene} | {seed} | {label} | {wall:.2f} | {f('reset')} | {f('exploring')} "
            f"| {f('reconstructing')} | {f('detecting')} | {f('planning')} "
            f"| {f('executing')} | {e} |"
        )
    return "\n".join(lines), all_lat


async def _load(
    url: str, clients: int, per_client: int, period: float = 0.0
) -> tuple[list[float], list[float], int]:
    """Each client: POST /reach then GET /reach/{id}, `per_client` times, one pair every
    `period` s (0: back to back, saturating the gateway)."""
    post_lat, get_lat, errors = [], [], 0
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, headers=H, timeout=30, limits=limits) as c:

        async def one(i: int) -> None:
            nonlocal errors
            await asyncio.sleep(period * (i / clients))  # spread the clients over a period
            for k in range(per_client):
                t_next = time.perf_counter() + period
                t0 = time.perf_counter()
                r = await c.post("/reach", json={"goal": "apple", "arm_id": f"ghost{i}-{k}"})
                post_lat.append(time.perf_counter() - t0)
                if r.status_code != 202:
                    errors += 1
                    continue
                t0 = time.perf_counter()
                g = await c.get(f"/reach/{r.json()['id']}")
                get_lat.append(time.perf_counter() - t0)
                errors += g.status_code != 200
                await asyncio.sleep(max(0.0, t_next - time.perf_counter()))

        await asyncio.gather(*(one(i) for i in range(clients)))
    return post_lat, get_lat, errors


def load_bench(clients: int, per_client: int, tmp: Path) -> str:
    spec = _spec(tmp, "open", perception=0, planning=0)
    spec = spec.model_copy(update={"control": 0})
    st = Stack(spec)
    try:
        st._spawn("hub", ["-m", "clients.cli.main", "zenoh-hub", "--listen", spec.endpoint])
        time.sleep(0.3)
        st._spawn(
            "gateway",
            ["-m", "server", "--port", str(spec.http_port)],
            {
                "HYREACH_API_KEY": KEY,
                "HYREACH_DB_PATH": str(tmp / "load.db"),
                "HYREACH_ZENOH__CONNECT": json.dumps([spec.endpoint]),
            },
        )
        for _ in range(200):
            try:
                if httpx.get(f"{spec.url}/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.1)
        # POST /reach needs a live worker of every kind: liveliness tokens stand in for them
        # (they serve no verb; the jobs name arms that are not live and end FAILED at once)
        session = open_session(ZenohSettings(connect=(spec.endpoint,), listen=()))
        tokens = [session.liveliness().declare_token(token_key(k, "standin")) for k in NEEDED]
        for _ in range(100):
            if httpx.get(f"{spec.url}/readyz", timeout=1).status_code == 200:
                break
            time.sleep(0.1)
        asyncio.run(_load(spec.url, 10, 5))  # warm up
        runs = []
        for period in (2.0, 1.0, 0.0):
            t0 = time.perf_counter()
            post, get, errors = asyncio.run(_load(spec.url, clients, per_client, period))
            runs.append((period, post, get, errors, time.perf_counter() - t0))
        for t in tokens:
            t.undeclare()
        session.close()
    finally:
        st.stop()
    lines = [
        f"{clients} concurrent clients, each {per_client} x (POST /reach, then GET /reach/{{id}}), "
        "paced at one pair per period per client (0: back to back, which saturates the one "
        "gateway process). The jobs name arms that are not live, so each ends FAILED at once: "
        "the figures are the gateway's own (validation, store writes, events).",
        "",
        "| period per client (s) | req/s | errors | POST p50 / p99 (ms) | GET p50 / p99 (ms) |",
        "| --- | --- | --- | --- | --- |",
    ]
    for period, post, get, errors, wall in runs:
        n = len(post) + len(get)
        lines.append(
            f"| {period:g} | {n / wall:.0f} | {errors} | {pct(post, 50) * 1e3:.1f} / "
            f"{pct(post, 99) * 1e3:.1f} | {pct(get, 50) * 1e3:.1f} / {pct(get, 99) * 1e3:.1f} |"
        )
    return "\n".join(lines)


def planning_bench(requests: int, tmp: Path) -> str:
    from hyreach.approach import approach_candidates
    from hyreach.primitive_sdf import bounding_box
    from sim_backend.ground_truth_grid import ground_truth_grid
    from sim_backend.scenes import instantiate, load_scene
    from workers.planning.messages import decode_reply, encode_request
    from workers.planning.problem import PlannerSettings
    from workers.runtime.client import WorkerClient
    from workers.runtime.session import ZenohSettings, open_session

    inst = instantiate(load_scene("obstacle"), 0)
    grid = ground_truth_grid(inst)
    lo, hi = bounding_box(inst.goal("red apple").shape)
    cands = approach_candidates(
        grid, (lo + hi) / 2, float(np.max(hi - lo) / 2), towards=np.array([0.3, 0.0, 0.5])
    )[:4]
    start = np.asarray(inst.scene.home, float)
    out = [
        "| planning workers | plans | wall (s) | plans/s | speed-up |",
        "| --- | --- | --- | --- | --- |",
    ]
    base = None
    for n in (1, 2):
        spec = _spec(tmp, f"plan{n}", perception=0, planning=n)
        st = Stack(spec)
        try:
            st._spawn("hub", ["-m", "clients.cli.main", "zenoh-hub", "--listen", spec.endpoint])
            time.sleep(0.3)
            for i in range(n):
                st.start_worker("planning", f"p{i + 1}")
            session = open_session(ZenohSettings(connect=(spec.endpoint,)))
            client = WorkerClient(session, "planning")
            t_wait = time.time()
            while len(client.live()) < n and time.time() - t_wait < 60:
                time.sleep(0.1)
            payloads = [
                encode_request(grid, start, cands, PlannerSettings(seed=s, time_budget=10))
                for s in range(requests)
            ]
            for p in payloads[:n]:  # warm: numba compile, distance fields
                client.call("plan", p, timeout=120)
            t0 = time.perf_counter()
            with ThreadPoolExecutor(2 * n) as pool:
                replies = list(pool.map(partial(client.call, "plan", timeout=120), payloads))
            wall = time.perf_counter() - t0
            ok = 0
            for r in replies:
                try:
                    decode_reply(r)
                    ok += 1
                except Exception:
                    pass
            client.close()
            session.close()
        finally:
            st.stop()
        rate = requests / wall
        base = base or rate
        out.append(
            f"| {n} | {requests} ({ok} found) | {wall:.1f} | {rate:.2f} | {rate / base:.2f}x |"
        )
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--oracle-perception", action="store_true")
    ap.add_argument("--scenes", nargs="+", default=["open", "obstacle", "clutter", "holes"])
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="hyreach-bench-"))
    trials = 1 if args.quick else 2
    reach, lat = reach_bench(
        args.scenes[:1] if args.quick else args.scenes, trials, args.oracle_perception, tmp
    )
    load = load_bench(100, 3 if args.quick else 5, tmp)
    plan = planning_bench(4 if args.quick else 12, tmp)
    flags = " --oracle-perception" if args.oracle_perception else ""
    who = (
        "the oracle perception worker (an ablation: ground-truth grid and goal; the service, "
        "planning and control are real)"
        if args.oracle_perception
        else "the real perception worker (RGB stereo, detection)"
    )
    ws = (
        f"WebSocket delivery (event written to received by a client, {len(lat)} live events): "
        f"p50 {pct(lat, 50) * 1e3:.1f} ms, p99 {pct(lat, 99) * 1e3:.1f} ms."
        if lat
        else ""
    )
    body = f"""## Service (issue 6)

{machine_line()}

### End-to-end reach through the gateway

`python -m bench.service_bench{flags}`: `POST /reach` ("the red apple", the arm reset into each
scene), followed on the WebSocket until the final event; stage times from the result (s).
Perception: {who}.

{reach}

{ws}

### Gateway under load (loopback)

{load}

### Planning throughput, 1 vs 2 planning workers

The same `plan` requests (obstacle scene, true grid, 4 candidates, seeds 0..n-1) sent
concurrently over zenoh; the client round-robins over the live workers.

{plan}
"""
    print(body)
    if not args.no_write:
        print(f"\nwritten to {write_section('service', body)}")


if __name__ == "__main__":
    main()

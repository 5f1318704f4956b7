"""The operator's page in a real headless Chromium (Debian's, driven by Playwright) against a
whole embedded stack in `open`: sign in, submit a reach and watch it to its end (stages, tip
views, the 3-D view), reload mid-reach, stop a second reach, reopen a finished one, and the
errors a person sees for a wrong key and a bad field. Screenshots go to $HYREACH_SCREENSHOTS
(docs/operator/ when refreshing the README's) or the test's temporary folder."""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from itertools import pairwise
from pathlib import Path

import cv2
import httpx
import numpy as np
import pytest
from playwright.sync_api import sync_playwright

from clients.web.browser import launch, wait_js
from clients.web.browser import sign_in as web_sign_in
from server.stack import Stack
from tests.server.conftest import KEY, running_stack, stack_client

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]

TERMINAL = ("DONE", "FAILED", "CANCELLED")


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    with running_stack(tmp_path_factory.mktemp("web"), perception=1, planning=1, control=1) as st:
        yield st


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    with sync_playwright() as pw:
        b = launch(pw)
        yield b
        b.close()


@pytest.fixture(scope="module")
def shots(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = os.environ.get("HYREACH_SCREENSHOTS")
    path = Path(out) if out else tmp_path_factory.mktemp("shots")
    path.mkdir(parents=True, exist_ok=True)
    return path


class Console:
    """Every console error and uncaught exception of a page."""

    def __init__(self, page) -> None:
        self.errors: list[str] = []
        page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        page.on("pageerror", lambda e: self.errors.append(f"uncaught: {e}"))


def open_page(browser, stack: Stack, width: int = 1280, height: int = 800):
    ctx = browser.new_context(viewport={"width": width, "height": height})
    page = ctx.new_page()
    return ctx, page, Console(page)


def sign_in(page, stack: Stack, key: str = KEY) -> None:
    web_sign_in(page, stack.spec.url, key)


def js(page, expr: str):
    return page.evaluate(f"() => {expr}")


def full_shot(page, path: Path) -> None:
    """The whole page, scrolled to the top first (the sticky header stays where it belongs)."""
    page.evaluate("() => window.scrollTo(0, 0)")
    page.screenshot(path=str(path), full_page=True)


def drawn_fraction(png: bytes) -> float:
    """The share of a screenshot's pixels that are not the 3-D view's clear colour."""
    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    clear = np.array([0xF8, 0xF6, 0xF4])  # BGR of 0xf4f6f8
    return float((np.abs(img.astype(int) - clear).sum(axis=2) > 30).mean())


def stored_seqs(http: httpx.Client, job: str) -> int:
    return int(http.get(f"/reach/{job}").json()["last_seq"])


def test_wrong_key_shows_a_clear_message(browser, stack: Stack, shots: Path) -> None:
    ctx, page, _ = open_page(browser, stack)  # (the 401 is a console line of Chromium's own)
    sign_in(page, stack, key="not-the-key-at-all")
    page.wait_for_selector("#signin-error:not([hidden])")
    text = page.inner_text("#signin-error")
    assert "refused this key (401)" in text, text
    assert page.is_hidden("#console")
    page.screenshot(path=str(shots / "signin-wrong-key.png"))
    ctx.close()


def test_field_errors_show_next_to_the_field(browser, stack: Stack) -> None:
    ctx, page, console = open_page(browser, stack)
    sign_in(page, stack)
    page.wait_for_selector("#console:not([hidden])")
    page.click("#options summary")
    page.wait_for_selector("#o-tau")
    assert page.input_value("#o-tau") == "6"  # the gateway's default, from its schema
    page.fill("#f-goal", "the red flurb")
    page.click("#submit")
    page.wait_for_selector('.field-error[data-for="goal"]:not(:empty)')
    assert "flurb" in page.inner_text('.field-error[data-for="goal"]')
    page.fill("#f-goal", "the red apple")
    page.fill("#o-tau", "99")
    page.click("#submit")
    page.wait_for_selector('.field-error[data-for="options.tau"]:not(:empty)')
    assert "50" in page.inner_text('.field-error[data-for="options.tau"]')
    assert js(page, "window.hyreachPage.job") is None  # nothing was submitted
    ctx.close()
    assert console.errors == [] or all("422" in e for e in console.errors), console.errors


def test_reach_watch_reload_stop_and_replay(browser, stack: Stack, shots: Path) -> None:
    ctx, page, console = open_page(browser, stack)
    sockets = []  # every event socket the page opens, through Playwright's proxy

    def proxied(ws) -> None:
        ws.connect_to_server()
        sockets.append(ws)

    page.route_web_socket(re.compile(r"/reach/[0-9a-f]{32}/events\?after=\d+$"), proxied)
    sign_in(page, stack)
    page.wait_for_selector("#console:not([hidden])")
    page.screenshot(path=str(shots / "submit.png"))
    page.click("#submit")
    wait_js(page, "window.hyreachPage.job !== null", 20)
    job = js(page, "window.hyreachPage.job")
    wait_js(page, "window.hyreachPage.views >= 2", 120)  # tip views drawn as they arrive
    # the network drops: the page reconnects with ?after= the last event it has
    seen = js(page, "window.hyreachPage.events.length")
    sockets[-1].close(code=4000, reason="network drop")
    wait_js(page, f"window.hyreachPage.events.length > {seen}", 60)
    assert len(sockets) >= 2
    after = int(sockets[1].url.rsplit("after=", 1)[1])
    assert after >= seen, (after, seen)
    full_shot(page, shots / "exploring.png")
    # reload mid-reach: the same events again, none lost or repeated
    before = js(page, "window.hyreachPage.events.map(e => e.seq)")
    assert before == list(range(1, len(before) + 1))
    page.reload()
    wait_js(page, f"window.hyreachPage.events.length >= {len(before)}", 30)
    assert js(page, "window.hyreachPage.job") == job
    after = js(page, "window.hyreachPage.events.map(e => e.seq)")
    assert after[: len(before)] == before
    wait_js(page, f"{list(TERMINAL)}.includes(window.hyreachPage.state)", 420)
    wait_js(page, "window.hyreachPage.scene3d && window.hyreachPage.scene3d.drawn", 30)
    seqs = js(page, "window.hyreachPage.events.map(e => e.seq)")
    with stack_client(stack) as http:
        assert seqs == list(range(1, stored_seqs(http, job) + 1))
    stages = page.locator("#timeline li").all_inner_texts()
    names = page.locator("#timeline li").evaluate_all("els => els.map(e => e.dataset.state)")
    assert names[0] == "QUEUED" and "EXPLORING" in names and names[-1] in TERMINAL, stages
    assert all(a != b for a, b in pairwise(names)), stages  # none twice in a row
    scene = js(page, "window.hyreachPage.scene3d")
    assert scene["points"] > 1000 and scene["occupied"] > 100, scene
    assert drawn_fraction(page.locator("#view3d canvas").screenshot()) > 0.02
    assert page.is_visible("#result")
    full_shot(page, shots / "finished.png")
    page.locator("#view3d").screenshot(path=str(shots / "view3d.png"))

    # a second reach, stopped mid-way with the big button
    page.click("#submit")
    wait_js(page, f"window.hyreachPage.job !== {job!r}", 20)
    second = js(page, "window.hyreachPage.job")
    wait_js(page, "window.hyreachPage.state === 'EXPLORING'", 60)
    page.click("#stop")
    wait_js(page, "window.hyreachPage.state === 'CANCELLED'", 60)
    page.wait_for_selector("#stop-outcome:not([hidden])")
    outcome = page.inner_text("#stop-outcome")
    assert "CANCELLED" in outcome and "arm0 halted" in outcome, outcome
    full_shot(page, shots / "stopped.png")
    with stack_client(stack) as http:
        assert http.get(f"/reach/{second}").json()["state"] == "CANCELLED"

    # the history, filtered by state, reopens the first job with its full replay
    page.select_option("#h-state", "CANCELLED")
    page.wait_for_selector(f'#history tr[data-job="{second}"]')
    # the filtered list replaces the rows once its request returns: wait for the first to go
    page.wait_for_selector(f'#history tr[data-job="{job}"]', state="detached", timeout=20_000)
    assert page.locator(f'#history tr[data-job="{second}"]').count() == 1
    page.select_option("#h-state", "")
    page.wait_for_selector(f'#history tr[data-job="{job}"]')
    page.locator(f'#history tr[data-job="{job}"] button').click()
    wait_js(page, f"window.hyreachPage.job === {job!r} && window.hyreachPage.final !== null", 30)
    assert js(page, "window.hyreachPage.events.map(e => e.seq)") == seqs
    page.locator("#history-card").screenshot(path=str(shots / "history.png"))
    ctx.close()
    assert console.errors == [], console.errors


def test_replay_first_paint_and_tablet_width(browser, stack: Stack, shots: Path) -> None:
    """A finished job opened by its address paints its replay; at a tablet's width too. The
    times are printed (bench.operator_page measures them for docs/BENCHMARKS.md)."""
    with stack_client(stack) as http:
        done = http.get("/reach", params={"state": "DONE"}).json()["items"]
        ended = done or http.get("/reach", params={"state": "FAILED"}).json()["items"]
    assert ended, "the previous test's reach is missing"  # (the stopped one has no 3-D view)
    job = ended[0]["id"]
    ctx, page, console = open_page(browser, stack, width=800, height=1180)
    sign_in(page, stack)
    page.wait_for_selector("#console:not([hidden])")
    page.goto(f"{stack.spec.url}/#job={job}")
    page.reload()
    wait_js(page, "window.hyreachPage.replayPaintedMs !== undefined", 30)
    first, full = js(
        page, "[window.hyreachPage.replayFirstPaintMs, window.hyreachPage.replayPaintedMs]"
    )
    print(f"replay: first paint {first:.0f} ms, 3-D drawn {full:.0f} ms")  # (pytest -s)
    assert 0 < first <= full
    assert js(page, "window.hyreachPage.scene3d.drawn") is True
    wait_js(page, "window.hyreachPage.views >= 1", 30)  # the tip views load after the paint
    width = js(page, "document.documentElement.scrollWidth")
    assert width <= 800, f"the page is {width} px wide at a tablet's 800"
    full_shot(page, shots / "tablet.png")
    ctx.close()
    assert console.errors == [], console.errors

"""Headless Debian Chromium for the page's tests and benchmark (Playwright drives it; it never
downloads a browser). This machine has no network but loopback, so nothing in the background
may reach out; WebGL runs in software (SwiftShader) for the 3-D view."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

CHROMIUM = Path(shutil.which("chromium") or "/usr/bin/chromium")
ARGS = (
    "--no-sandbox",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--no-first-run",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
)


def launch(playwright: Any) -> Any:
    """A headless Chromium browser (Playwright's `Browser`) from Debian's package."""
    if not CHROMIUM.exists():
        raise FileNotFoundError(f"{CHROMIUM} is missing: scripts/bootstrap.sh installs chromium")
    return playwright.chromium.launch(executable_path=str(CHROMIUM), args=list(ARGS), headless=True)


def sign_in(page: Any, base_url: str, key: str) -> None:
    """Open the page at `base_url` and sign in with `key`."""
    page.goto(base_url + "/")
    page.fill("#key", key)
    page.click("#signin-form button[type=submit]")


def wait_js(page: Any, expr: str, timeout_s: float) -> None:
    """Until the JavaScript expression `expr` is true in `page`."""
    page.wait_for_function(f"() => {expr}", timeout=timeout_s * 1000, polling=200)

"""The vendored three.js files are the ones its README names (unchanged from the npm package,
licence beside them), and every module the page imports is served from this tree."""

from __future__ import annotations

import hashlib
import re

from clients.web import STATIC

VENDOR = STATIC / "vendor" / "three"


def test_vendored_files_match_their_recorded_hashes() -> None:
    table = re.findall(
        r"^\| (\S+) \| \S+ \| ([0-9a-f]{64}) \|$", (VENDOR / "README.md").read_text(), re.M
    )
    assert {name for name, _ in table} == {
        "three.module.min.js",
        "three.core.min.js",
        "OrbitControls.js",
    }
    for name, digest in table:
        assert hashlib.sha256((VENDOR / name).read_bytes()).hexdigest() == digest, name
    assert "MIT License" in (VENDOR / "LICENSE").read_text()


def test_every_import_resolves_inside_the_page() -> None:
    """No module is fetched from outside the gateway: each import is /ui/..., relative, or
    `three` (the import map's)."""
    for js in STATIC.glob("*.js"):
        text = js.read_text()
        specs = re.findall(r'^import .* from "([^"]+)";$', text, re.M)
        specs += re.findall(r'import\("([^"]+)"\)', text)
        for spec in specs:
            assert spec == "three" or spec.startswith("/ui/"), (js.name, spec)
            if spec.startswith("/ui/"):
                assert (STATIC / spec.removeprefix("/ui/")).is_file(), spec
    html = (STATIC / "index.html").read_text()
    assert '"three": "/ui/vendor/three/three.module.min.js"' in html
    assert "http://" not in html and "https://" not in html

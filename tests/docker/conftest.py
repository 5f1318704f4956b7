"""Shared by the deployment tests: pyproject.toml, and the hyreach wheel, built once per session
(a few seconds) from a copy of the source tree, so the checkout gets no build/ or egg-info."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
# top-level entries of the checkout a wheel never needs (large, generated or local)
_NOT_COPIED = {"out", "build", "dist", "tests", "docs"}


def _ignore(directory: str, names: list[str]) -> set[str]:
    skip = {n for n in names if n == "__pycache__" or n.endswith((".pyc", ".egg-info"))}
    if Path(directory).resolve() == ROOT:
        skip |= {n for n in names if n in _NOT_COPIED or n.startswith(".")}
    return skip


@pytest.fixture(scope="session")
def pyproject() -> dict[str, Any]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


@pytest.fixture(scope="session")
def top_packages(pyproject: dict[str, Any]) -> list[str]:
    """The top-level packages the wheel ships (pyproject's packages.find `include`)."""
    include = pyproject["tool"]["setuptools"]["packages"]["find"]["include"]
    names = sorted({p.rstrip("*").rstrip(".") for p in include})
    assert all((ROOT / n / "__init__.py").is_file() for n in names), names
    return names


@pytest.fixture(scope="session")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=_ignore, symlinks=True)
    pip = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation"]
    r = subprocess.run(
        [*pip, "--no-index", "--quiet", "--wheel-dir", str(tmp / "dist"), str(src)],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    (whl,) = (tmp / "dist").glob("hyreach-*.whl")
    return whl


@pytest.fixture(scope="session")
def wheel_names(wheel: Path) -> set[str]:
    with zipfile.ZipFile(wheel) as z:
        return set(z.namelist())


# the deployment's zenoh router config (docker-compose mounts this file) and its credentials
ROUTER_CONFIG = ROOT / "docker" / "zenoh" / "router.json5"
MAKE_CREDENTIALS = ROOT / "docker" / "zenoh" / "make-credentials.sh"
IDENTITIES = ("gateway", "arm", "perception", "planning", "control")


def make_credentials(directory: Path) -> Path:
    """Fresh credentials in `directory` by the deployment's script: `users` (the router's
    dictionary) and `<user>.password` for each identity; returns `directory`."""
    r = subprocess.run(
        ["sh", str(MAKE_CREDENTIALS), str(directory)], capture_output=True, text=True, timeout=30
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return directory


def router_config(endpoint: str, users: Path) -> Any:
    """The deployment's router config as compose runs it, but listening on `endpoint` and
    reading the dictionary `users` (compose: the secret /run/secrets/zenoh_users)."""
    import json

    import zenoh

    config = zenoh.Config.from_file(str(ROUTER_CONFIG))
    config.insert_json5("listen/endpoints", json.dumps([endpoint]))
    config.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(users)))
    return config

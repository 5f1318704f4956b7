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

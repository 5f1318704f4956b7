"""docker/Dockerfile, read (no Docker engine runs here): a build stage makes the hyreach wheel
from every package; the runtime stage installs that wheel, CPU torch at pyproject's pin and the
Debian libraries the binary wheels link against (open3d's libOpen3D above all), and copies no
source tree; .dockerignore keeps what the build copies."""

from __future__ import annotations

import fnmatch
import re
import shlex
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCKERFILE = ROOT / "docker" / "Dockerfile"

# what libOpen3D (and numba's OpenMP layer) link that python:3.11-slim may lack, by Debian package
SONAME_PACKAGES = {
    "libGL.so.1": "libgl1",
    "libEGL.so.1": "libegl1",
    "libX11.so.6": "libx11-6",
    "libgomp.so.1": "libgomp1",
    "libusb-1.0.so.0": "libusb-1.0-0",
    "libudev.so.1": "libudev1",
    "libidn2.so.0": "libidn2-0",
}
# in every python:3.11-slim (glibc, the C++ runtime, zlib)
BASE_SONAMES = {
    "libc.so.6",
    "libm.so.6",
    "libdl.so.2",
    "libpthread.so.0",
    "librt.so.1",
    "ld-linux-x86-64.so.2",
    "libstdc++.so.6",
    "libgcc_s.so.1",
    "libz.so.1",
}


def _instructions(text: str) -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) with continuation lines joined and comment lines dropped, as
    Docker reads them."""
    out: list[tuple[str, str]] = []
    pending = ""
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        full = pending + line
        pending = ""
        op, _, args = full.partition(" ")
        out.append((op.upper(), args.strip()))
    assert not pending, "a continued line runs off the end of the Dockerfile"
    return out


def _stages(text: str) -> list[dict[str, Any]]:
    stages: list[dict[str, Any]] = []
    for op, args in _instructions(text):
        if op == "FROM":
            m = re.fullmatch(r"(\S+)(?:\s+AS\s+(\S+))?", args, flags=re.IGNORECASE)
            assert m, args
            stages.append({"base": m.group(1), "name": m.group(2), "steps": []})
        elif stages:
            stages[-1]["steps"].append((op, args))
    return stages


@pytest.fixture(scope="module")
def stages() -> list[dict[str, Any]]:
    return _stages(DOCKERFILE.read_text())


def _runs(stage: dict[str, Any]) -> list[str]:
    return [a for op, a in stage["steps"] if op == "RUN"]


def _copies(stage: dict[str, Any]) -> list[list[str]]:
    return [shlex.split(a) for op, a in stage["steps"] if op == "COPY"]


def _apt_packages(stage: dict[str, Any]) -> set[str]:
    pkgs: set[str] = set()
    for run in _runs(stage):
        words_all = shlex.split(run)
        starts = [0] + [i + 1 for i, w in enumerate(words_all) if w == "&&"]
        for i in starts:
            words = words_all[i:]
            words = words[: words.index("&&")] if "&&" in words else words
            if words[:2] == ["apt-get", "install"]:
                assert "apt-get update" in run, "apt-get install without apt-get update first"
                pkgs |= {w for w in words[2:] if not w.startswith("-")}
    return pkgs


def _args(text: str) -> dict[str, str]:
    return dict(a.split("=", 1) for op, a in _instructions(text) if op == "ARG" and "=" in a)


def test_a_build_stage_and_a_python_311_runtime_stage(stages: list[dict[str, Any]]) -> None:
    assert [s["name"] for s in stages] == ["build", "runtime"]
    args = _args(DOCKERFILE.read_text())
    for s in stages:
        base = s["base"]
        if base.startswith("${"):
            base = args[base.strip("${}")]
        assert base.startswith("python:3.11"), base  # requires-python = ">=3.11,<3.12"


def test_runtime_stage_installs_the_libraries_open3d_links(stages: list[dict[str, Any]]) -> None:
    installed = _apt_packages(stages[-1])
    missing = set(SONAME_PACKAGES.values()) - installed
    assert not missing, f"the runtime stage does not apt-get install {sorted(missing)}"


def test_open3d_links_nothing_else(stages: list[dict[str, Any]]) -> None:
    """Every library libOpen3D needs (its ELF NEEDED entries, read from the installed open3d) is
    bundled with it, in the slim base image, or installed by the runtime stage: an open3d
    upgrade that links something new fails here, not in a container."""
    import importlib.util

    spec = importlib.util.find_spec("open3d")
    readelf = shutil.which("readelf")
    if spec is None or spec.origin is None or readelf is None:
        pytest.skip("needs open3d and readelf")
    folder = Path(spec.origin).parent
    libs = sorted(folder.glob("libOpen3D.so*"))
    assert libs, f"no libOpen3D in {folder}"
    out = subprocess.run([readelf, "-d", str(libs[0])], capture_output=True, text=True).stdout
    needed = set(re.findall(r"\(NEEDED\).*\[(.+?)\]", out))
    assert needed, out[:500]
    bundled = {p.name for p in folder.rglob("*.so*")}
    unknown = needed - bundled - BASE_SONAMES - set(SONAME_PACKAGES)
    assert not unknown, f"libOpen3D links {sorted(unknown)}: add their Debian packages"
    installed = _apt_packages(stages[-1])
    for soname in needed & set(SONAME_PACKAGES):
        assert SONAME_PACKAGES[soname] in installed, (soname, SONAME_PACKAGES[soname])


def test_build_stage_builds_the_wheel_from_every_package(
    stages: list[dict[str, Any]], top_packages: list[str]
) -> None:
    build = stages[0]
    copied = {Path(src).name for c in _copies(build) for src in c[:-1] if not src.startswith("--")}
    missing = {"pyproject.toml", "README.md", *top_packages} - copied
    assert not missing, f"the build stage does not COPY {sorted(missing)}"
    assert any("pip wheel" in r and "--no-deps" in r for r in _runs(build))


def test_runtime_stage_installs_the_wheel_and_cpu_torch(
    stages: list[dict[str, Any]], top_packages: list[str], pyproject: dict[str, Any]
) -> None:
    runtime = stages[-1]
    copies = _copies(runtime)
    assert any(c[0] == "--from=build" for c in copies), "the runtime stage takes no wheel"
    for c in copies:  # nothing of the source tree: the packages come from the wheel
        assert not {Path(s).name for s in c[:-1]} & set(top_packages), c
    runs = _runs(runtime)
    assert any(re.search(r"pip install\b.*hyreach-\*\.whl", r) for r in runs)
    # torch at pyproject's pin, from PyTorch's CPU index
    (pin,) = [d for d in pyproject["project"]["dependencies"] if d.startswith("torch")]
    args = _args(DOCKERFILE.read_text())
    assert pin == f"torch=={args['TORCH_VERSION']}"
    assert args["TORCH_INDEX_URL"] == "https://download.pytorch.org/whl/cpu"
    (torch_run,) = [r for r in runs if "torch==" in r and "--index-url" in r]
    assert "$TORCH_INDEX_URL" in torch_run and "${TORCH_VERSION}" in torch_run
    # the gateway is the default command, as the compose file's gateway service runs it
    (cmd,) = [a for op, a in runtime["steps"] if op == "CMD"]
    assert cmd.startswith('["python", "-m", "server"')


def test_dockerignore_keeps_what_the_build_copies(stages: list[dict[str, Any]]) -> None:
    patterns = [
        p.strip()
        for p in (ROOT / ".dockerignore").read_text().splitlines()
        if p.strip() and not p.startswith("#")
    ]
    assert {".venv", "out", ".git"} <= set(patterns)  # the context is the repository root
    for c in _copies(stages[0]):
        for src in c[:-1]:
            for p in patterns:
                assert not fnmatch.fnmatch(src, p), f"{src} is copied but .dockerignore has {p}"

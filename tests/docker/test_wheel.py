"""The hyreach wheel, as docker/Dockerfile installs it. Fast: it holds every module any of its
modules imports, every file the packages read at run time and every module the compose
services run. Slow: installed into a clean virtual environment (the project's dependencies
made importable by a .pth file, the checkout kept off sys.path: it runs from a temporary
directory), every entry point imports from site-packages, the weights load from there, every
command's --help runs from the console script, and the compose services (a zenoh router with
the deployment's config, docker/zenoh/router.json5, and fresh credentials standing in for
zenohd: every service logs in and does its part under its access control) and `hyreach serve`
start and pass their health checks."""

from __future__ import annotations

import ast
import json
import os
import signal
import socket
import subprocess
import sys
import sysconfig
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml

from tests.docker.conftest import ROUTER_CONFIG, make_credentials

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = ROOT / "docker" / "docker-compose.yml"
WORKERS = ("arm", "perception", "planning", "control")
# what `hyreach worker KIND` imports to serve (clients/cli/worker_commands.py)
WORKER_MODULES = {
    "perception": ["workers/perception/worker.py"],
    "planning": ["workers/planning/worker.py"],
    "control": ["workers/control/worker.py"],
    "arm": ["workers/arm/node.py", "sim_backend/factory.py"],
}
START_TIMEOUT_S = 240.0  # every process up and healthy, on a loaded 2-core machine


def _module_file(names: set[str], module: str) -> str | None:
    base = module.replace(".", "/")
    for candidate in (f"{base}.py", f"{base}/__init__.py"):
        if candidate in names:
            return candidate
    return None


def _entry_points(wheel_names: set[str], wheel: Path) -> dict[str, str]:
    import zipfile

    (ep,) = [n for n in wheel_names if n.endswith(".dist-info/entry_points.txt")]
    with zipfile.ZipFile(wheel) as z:
        text = z.read(ep).decode()
    out: dict[str, str] = {}
    section = ""
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("["):
            section = line.strip("[]")
        elif "=" in line and section == "console_scripts":
            name, _, target = line.partition("=")
            out[name.strip()] = target.strip()
    return out


# ---- the wheel's contents (fast) ----


def test_wheel_holds_every_runtime_file(wheel_names: set[str], top_packages: list[str]) -> None:
    """Every non-Python file in the packages (weights, checkpoints, scene files, ...) is
    package data: the code finds them next to its modules, in site-packages too."""
    files = [
        p.relative_to(ROOT).as_posix()
        for pkg in top_packages
        for p in (ROOT / pkg).rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.suffix not in (".py", ".pyc", ".md")
    ]
    assert "workers/control/checkpoints/pose2act.pt" in files
    assert "workers/perception/detection/weights/regions.pt" in files
    missing = sorted(set(files) - wheel_names)
    assert not missing, f"not in the wheel (pyproject.toml's package-data): {missing}"


def test_every_project_import_resolves_in_the_wheel(
    wheel: Path, wheel_names: set[str], top_packages: list[str]
) -> None:
    """Every `import X` / `from X import ...` of a project module, at any depth (lazy imports
    inside functions included), names a module the wheel holds: a package left out of the
    wheel (or of the image) fails here, not when a worker starts."""
    import zipfile

    missing: set[str] = set()
    with zipfile.ZipFile(wheel) as z:
        for name in sorted(n for n in wheel_names if n.endswith(".py")):
            tree = ast.parse(z.read(name).decode(), filename=name)
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    mods = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    mods = [node.module]
                    mods += [f"{node.module}.{a.name}" for a in node.names]  # maybe submodules
                    mods = mods[:1] + [m for m in mods[1:] if _module_file(wheel_names, m)]
                else:
                    continue
                for m in mods:
                    if m.split(".")[0] in top_packages and not _module_file(wheel_names, m):
                        missing.add(f"{m} (imported in {name})")
    assert not missing, sorted(missing)


def test_wheel_holds_what_the_compose_services_run(wheel: Path, wheel_names: set[str]) -> None:
    compose = yaml.safe_load(COMPOSE.read_text())
    scripts = _entry_points(wheel_names, wheel)
    assert scripts == {"hyreach": "clients.cli.main:main"}
    for name, svc in compose["services"].items():
        if name == "zenoh":
            continue
        for cmd in (svc["command"], svc["healthcheck"]["test"][1:]):
            if cmd[0] == "hyreach":
                module = scripts["hyreach"].split(":")[0]
            elif cmd[:2] == ["python", "-m"]:
                module = cmd[2]
                assert _module_file(wheel_names, f"{module}.__main__") or _module_file(
                    wheel_names, module
                ), f"{name}: python -m {module} is not in the wheel"
            else:
                assert cmd[:2] == ["python", "-c"], cmd  # the gateway's urllib check
                continue
            assert _module_file(wheel_names, module), f"{name}: {module} is not in the wheel"
        if name in WORKER_MODULES:
            for f in WORKER_MODULES[name]:
                assert f in wheel_names, f"{name}: {f} is not in the wheel"


# ---- the wheel installed outside the repository (slow) ----


@dataclass
class Installed:
    python: Path
    bin: Path
    site: Path
    cwd: Path  # outside the checkout
    env: dict[str, str]

    def cmd(self, argv: list[str]) -> list[str]:
        """`hyreach ...` and `python ...` from the clean environment."""
        if argv[0] in ("hyreach", "python"):
            return [str(self.bin / argv[0]), *argv[1:]]
        return argv

    def run(
        self, argv: list[str], timeout: float = 120.0, env: dict[str, str] | None = None
    ) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            self.cmd(argv),
            cwd=self.cwd,
            env={**self.env, **(env or {})},
            capture_output=True,
            text=True,
            timeout=timeout,
            stdin=subprocess.DEVNULL,
        )

    def start(self, argv: list[str], log: Path, env: dict[str, str] | None = None) -> Any:
        with log.open("wb") as out:
            return subprocess.Popen(
                self.cmd(argv),
                cwd=self.cwd,
                env={**self.env, **(env or {})},
                stdout=out,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
            )


@pytest.fixture(scope="module")
def installed(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Installed:
    tmp = tmp_path_factory.mktemp("installed")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    # the dependencies: this interpreter's site-packages (the project's venv), after the
    # clean one on sys.path, so the wheel's packages win over the checkout's editable install
    deps = dict.fromkeys(sysconfig.get_paths()[k] for k in ("purelib", "platlib"))
    assert str(site) not in deps
    (site / "_hyreach_test_deps.pth").write_text("".join(f"{d}\n" for d in deps))
    pip = [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps"]
    r = subprocess.run(
        [*pip, "--no-index", "--quiet", str(wheel)],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    cwd, home = tmp / "run", tmp / "home"
    cwd.mkdir()
    home.mkdir()
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("PYTHON", "HYREACH_", "VIRTUAL_ENV", "XDG_CACHE_HOME"))
    }
    env.update(
        HOME=str(home),  # ~/.cache/hyreach (serve.json, the arm's URDF cache) stays here
        PATH=f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}",
        PYTHONUNBUFFERED="1",
        PYTHONNOUSERSITE="1",
    )
    return Installed(python, venv / "bin", site, cwd, env)


IMPORT_CHECK = r"""
import importlib, json, sys, sysconfig
from pathlib import Path

root, site = Path(sys.argv[1]).resolve(), Path(sysconfig.get_paths()["purelib"]).resolve()
assert not any(Path(p or ".").resolve() == root for p in sys.path), sys.path
files = {}
for m in sys.argv[2:]:
    files[m] = importlib.import_module(m).__file__

from workers.control.policy import DEFAULT_CHECKPOINT, Pose2ActPolicy
from workers.perception.detection.classifier import WEIGHTS, load_classifier
from workers.control.img2act.policy import Img2ActPolicy, checkpoint_path
from sim_backend.scenes import load_scene
from sim_backend.scenes.loader import builtin_scene_names, builtin_scene_path
from bench.eval.img2act import default_models
from server.app import create_app
from server.settings import GatewaySettings

Pose2ActPolicy.load()
load_classifier()
scenes = builtin_scene_names()
for s in scenes:
    load_scene(s)
    Img2ActPolicy.load(checkpoint_path(s))
create_app(GatewaySettings(api_key="wheel-test-key", db_path=":memory:"))
files["pose2act"] = str(DEFAULT_CHECKPOINT)
files["regions"] = str(WEIGHTS)
files.update({f"scene {s}": str(builtin_scene_path(s)) for s in scenes})
files.update({f"img2act {s}": str(checkpoint_path(s)) for s in scenes})
files["eval default models"] = default_models().format(scene=scenes[0])
print(json.dumps({"site": str(site), "scenes": scenes, "files": files}))
"""
ENTRY_MODULES = [
    "clients.cli.main",
    "server.__main__",
    "server.app",
    "server.stack",
    "workers.perception.worker",
    "workers.planning.worker",
    "workers.control.worker",
    "workers.arm.node",
    "sim_backend.factory",
    "bench.eval.run",
]


@pytest.mark.slow
def test_entry_points_and_weights_load_from_site_packages(installed: Installed) -> None:
    r = installed.run(["python", "-c", IMPORT_CHECK, str(ROOT), *ENTRY_MODULES], timeout=240)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    site = Path(out["site"])
    assert set(out["scenes"]) >= {"open", "obstacle", "clutter", "holes"}
    for what, f in out["files"].items():
        path = Path(f).resolve()
        assert path.is_relative_to(site), f"{what} comes from {path}, not {site}"
        assert path.is_file(), f"{what}: {path}"


@pytest.mark.slow
def test_every_command_helps_from_the_console_script(installed: Installed) -> None:
    commands = [
        ["hyreach", "--help"],
        *(["hyreach", "worker", kind, "--help"] for kind in WORKERS),
        ["hyreach", "live", "--help"],
        ["hyreach", "zenoh-hub", "--help"],
        ["hyreach", "serve", "--help"],
        ["hyreach", "eval", "--help"],
        ["hyreach", "reach", "--help"],
        ["python", "-m", "server", "--help"],
        ["python", "-m", "clients.cli.main", "--help"],  # how `hyreach serve` starts children
    ]
    for argv in commands:
        r = installed.run(argv)
        assert r.returncode == 0 and "usage:" in r.stdout, (argv, r.stdout[-800:], r.stderr[-2000:])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _tail(log: Path, n: int = 3000) -> str:
    return f"--- {log.name} ---\n{log.read_text(errors='replace')[-n:]}"


def _errors(log: str) -> list[str]:
    """The exception line of each traceback in `log`, but the gateway's shutdown on SIGINT
    (asyncio's runner cancels uvicorn's task and re-raises the KeyboardInterrupt)."""
    out = []
    for chunk in log.split("Traceback (most recent call last):")[1:]:
        lines = [ln for ln in chunk.splitlines() if ln.strip()]
        last = next((ln for ln in lines if not ln.startswith((" ", "\t"))), "?").strip()
        if last not in ("KeyboardInterrupt", "asyncio.exceptions.CancelledError"):
            out.append(last)
    return out


def _stop(procs: dict[str, Any], grace: float = 20.0) -> dict[str, int]:
    """SIGTERM each in turn and wait for it (as `docker compose down` stops the dependents
    before what they depend on); SIGKILL the process group of one that outlives `grace`."""
    codes = {}
    for name, p in procs.items():
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
        try:
            codes[name] = p.wait(grace)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            codes[name] = p.wait(10)
    return codes


# the zenohd service: a router with the deployment's config (argv: config, endpoint, users)
ROUTER = r"""
import json, signal, sys, threading, zenoh
config = zenoh.Config.from_file(sys.argv[1])
config.insert_json5("listen/endpoints", json.dumps([sys.argv[2]]))
config.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(sys.argv[3]))
session = zenoh.open(config)
print(json.dumps({"zenoh_router": sys.argv[2]}), flush=True)
done = threading.Event()
for sig in (signal.SIGINT, signal.SIGTERM):
    signal.signal(sig, lambda *_: done.set())
done.wait()
session.close()
"""
SECRETS = "/run/secrets/zenoh_"  # compose's secret files: /run/secrets/zenoh_<user>


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_the_compose_services_start_from_the_wheel(installed: Installed, tmp_path: Path) -> None:
    """Each compose service's command and health check, as written there, from the installed
    wheel; a zenoh router with the deployment's config (authentication and access control)
    and fresh credentials stands in for the zenohd service, each service reading its own
    password file; the gateway listens on loopback and a free port."""
    compose = yaml.safe_load(COMPOSE.read_text())
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    port = _free_port()
    key = "wheel-test-key-0123456789"
    creds = make_credentials(tmp_path / "credentials")

    def local(word: str) -> str:
        return (
            word.replace("tcp/zenoh:7447", endpoint)
            .replace("${HYREACH_SCENE:-clutter}", "clutter")
            .replace("127.0.0.1:8000", f"127.0.0.1:{port}")
        )

    procs: dict[str, Any] = {}  # in start order
    logs: dict[str, Path] = {}
    checks: dict[str, list[str]] = {}
    healthy: set[str] = set()
    ids: dict[str, str] = {}
    envs: dict[str, dict[str, str]] = {}  # each service's environment: its health check's too
    services = {n: svc for n, svc in compose["services"].items() if n != "zenoh"}
    assert set(services) == {"gateway", *WORKERS}
    try:
        logs["zenoh"] = tmp_path / "zenoh.log"
        router = [str(ROUTER_CONFIG), endpoint, str(creds / "users")]
        procs["zenoh"] = installed.start(["python", "-c", ROUTER, *router], logs["zenoh"])
        deadline = time.monotonic() + START_TIMEOUT_S
        while "zenoh_router" not in logs["zenoh"].read_text():  # listening: it is healthy
            assert procs["zenoh"].poll() is None, _tail(logs["zenoh"])
            assert time.monotonic() < deadline, _tail(logs["zenoh"])
            time.sleep(0.2)
        healthy.add("zenoh")
        while len(healthy) < len(services) + 1:
            for name, svc in services.items():  # start what depends only on healthy services
                if name in procs or not set(svc["depends_on"]) <= healthy:
                    continue
                assert all(d["condition"] == "service_healthy" for d in svc["depends_on"].values())
                cmd = [local(c) for c in svc["command"]]
                if name == "gateway":
                    cmd[cmd.index("--host") + 1] = "127.0.0.1"
                    cmd[cmd.index("--port") + 1] = str(port)
                else:
                    ids[name] = cmd[cmd.index("--id") + 1]
                env = {k: local(str(v)) for k, v in svc.get("environment", {}).items()}
                secret = env["HYREACH_ZENOH__PASSWORD_FILE"]
                assert secret.startswith(SECRETS), secret
                env["HYREACH_ZENOH__PASSWORD_FILE"] = str(
                    creds / f"{secret.removeprefix(SECRETS)}.password"
                )
                envs[name] = env
                if "HYREACH_API_KEY" in env:
                    env["HYREACH_API_KEY"] = key
                if "HYREACH_DB_PATH" in env:
                    env["HYREACH_DB_PATH"] = str(tmp_path / "hyreach.db")
                if "HYREACH_SCENES_DIR" in env:  # the arm's scenes volume: its default source
                    env["HYREACH_SCENES_DIR"] = str(COMPOSE.parent / "scenes")
                logs[name] = tmp_path / f"{name}.log"
                procs[name] = installed.start(cmd, logs[name], env)
                test = svc["healthcheck"]["test"]
                assert test[0] == "CMD", test
                checks[name] = [local(c) for c in test[1:]]
            for name, p in procs.items():
                assert p.poll() is None, f"{name} exited with {p.returncode}\n" + _tail(logs[name])
            for name in [n for n in checks if n not in healthy]:
                if installed.run(checks[name], timeout=60, env=envs[name]).returncode == 0:
                    healthy.add(name)
            if time.monotonic() > deadline:
                late = sorted(set(services) - healthy)
                pytest.fail(
                    f"not healthy after {START_TIMEOUT_S:.0f} s: {late}\n"
                    + "\n".join(_tail(logs[n]) for n in late if n in logs)
                )
            time.sleep(0.5)
        req = urllib.request.Request(f"http://127.0.0.1:{port}/workers", headers={"X-API-Key": key})
        with urllib.request.urlopen(req, timeout=10) as resp:
            live = json.loads(resp.read())["workers"]
        for kind, wid in ids.items():
            assert wid in live.get(kind, []), (kind, live)
    finally:  # as `docker compose down`: dependents first, the router last
        codes = _stop(dict(reversed(procs.items())))
    # uvicorn shuts down gracefully on SIGTERM, then re-raises it: the gateway ends by it
    bad = {n: c for n, c in codes.items() if c != 0 and (n, c) != ("gateway", -signal.SIGTERM)}
    assert not bad, f"did not stop cleanly on SIGTERM: {bad}\n" + "\n".join(
        _tail(logs[n]) for n in bad
    )


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_hyreach_serve_starts_the_stack_from_the_wheel(
    installed: Installed, tmp_path: Path
) -> None:
    """`hyreach serve` (the hub, the gateway and every worker as `python -m ...` children of
    the clean environment's interpreter) comes up, says so, and stops on Ctrl-C."""
    log, logs = tmp_path / "serve.log", tmp_path / "logs"
    argv = ["hyreach", "serve", "--port", str(_free_port()), "--hub-port", str(_free_port())]
    argv += ["--db", str(tmp_path / "serve.db"), "--logs", str(logs)]
    argv += ["--ready-timeout", str(START_TIMEOUT_S)]
    out = tmp_path / "serve.out"
    with out.open("wb") as stdout, log.open("wb") as stderr:
        proc = subprocess.Popen(
            installed.cmd(argv),
            cwd=installed.cwd,
            env=installed.env,
            stdout=stdout,
            stderr=stderr,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
    try:
        deadline = time.monotonic() + START_TIMEOUT_S + 30
        ready = None
        while ready is None:
            assert proc.poll() is None, f"serve exited with {proc.returncode}\n" + _tail(log)
            for line in out.read_text().splitlines():
                if line.startswith("{") and '"gateway"' in line:
                    ready = json.loads(line)
            if ready is None:
                assert time.monotonic() < deadline, "serve not ready\n" + _tail(log)
                time.sleep(0.5)
        assert all(ready["workers"].get(kind) for kind in WORKERS), ready
        proc.send_signal(signal.SIGINT)  # Ctrl-C
        assert proc.wait(60) == 0, _tail(log)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
    assert "hyreach serve: stopped" in log.read_text()
    for child in sorted(logs.glob("*.log")):
        errors = _errors(child.read_text(errors="replace"))
        assert not errors, f"{errors}\n" + _tail(child)

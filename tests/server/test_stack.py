"""The embedded stack's children (`server.stack`): the environment they start with."""

from __future__ import annotations

import time
from pathlib import Path

from server.stack import THREAD_VARIABLES, Stack, StackSpec, child_environment
from tests.server.conftest import KEY, free_port


def test_children_get_one_math_thread_each_unless_the_environment_says_otherwise() -> None:
    spec = StackSpec(api_key=KEY, threads=1)
    env = child_environment(spec, {"EXTRA": "x"}, parent={"PATH": "/bin", "OMP_NUM_THREADS": "4"})
    assert env["OMP_NUM_THREADS"] == "4"  # the operator's own choice wins
    assert all(env[v] == "1" for v in THREAD_VARIABLES if v != "OMP_NUM_THREADS")
    assert env["PATH"] == "/bin" and env["EXTRA"] == "x"
    env = child_environment(spec.model_copy(update={"threads": 3}), {}, parent={})
    assert {env[v] for v in THREAD_VARIABLES} == {"3"}


def test_a_spawned_child_runs_its_math_libraries_on_the_threads_it_was_given(
    tmp_path: Path,
) -> None:
    """A real child (spawned as the stack spawns its workers) sees the variables, and torch in
    it runs its operators on that many threads."""
    spec = StackSpec(api_key=KEY, hub_port=free_port(), log_dir=tmp_path / "logs", threads=1)
    st = Stack(spec)
    names = repr(THREAD_VARIABLES)
    code = (
        "import os, torch;"
        f"print('vars', sorted({{os.environ[v] for v in {names}}}), 'torch', "
        "torch.get_num_threads())"
    )
    p = st._spawn("probe", ["-c", code])
    try:
        t0 = time.time()
        while p.popen.poll() is None and time.time() - t0 < 30:
            time.sleep(0.05)
    finally:
        st.stop()
    out = p.log.read_text()
    assert p.popen.returncode == 0, out
    assert "vars ['1'] torch 1" in out, out

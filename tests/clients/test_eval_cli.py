"""`hyreach eval`'s arguments live in the CLI and `bench.eval` is imported only when the command
runs: every other command (the workers, the gateway's stack, the health checks) starts without
the `bench` package; the defaults agree with the harness."""

import subprocess
import sys
from pathlib import Path

from bench.eval.trials import METHODS
from clients.cli import eval_commands
from clients.cli.main import build_parser

ROOT = Path(__file__).resolve().parents[2]

WITHOUT_BENCH = r"""
import sys
sys.modules["bench"] = None  # any import of bench or below fails
from clients.cli.main import build_parser, main
ns = build_parser().parse_args(["worker", "perception", "--id", "v1"])
assert ns.kind == "perception" and ns.id == "v1"
assert build_parser().parse_args(["eval", "--trials", "2"]).trials == 2
assert not [m for m in sys.modules if m.startswith("bench.")]
try:
    main(["eval", "--trials", "1"])
except SystemExit as exc:
    print("EXIT", exc.code)
"""


def test_every_command_parses_without_bench() -> None:
    r = subprocess.run(
        [sys.executable, "-c", WITHOUT_BENCH], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert "EXIT hyreach eval needs the `bench` package" in r.stdout


def test_eval_arguments_match_the_harness() -> None:
    from bench.eval import run

    assert eval_commands.METHODS_HELP.split(",") == list(METHODS)
    assert run.PLAN_ITERATIONS == eval_commands.PLAN_ITERATIONS == 4000
    ns = build_parser().parse_args(["eval"])
    assert ns.func is eval_commands.cmd_eval
    assert ns.plan_iterations == 4000 and ns.img2act_models is None


def test_the_default_img2act_models_are_the_committed_checkpoints() -> None:
    from bench.eval.img2act import default_models, model_path

    for scene in ("open", "obstacle", "clutter", "holes"):
        path = model_path(default_models(), scene)
        assert path.is_absolute() and path.is_file(), path

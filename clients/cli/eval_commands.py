"""`hyreach eval`: the evaluation harness (`bench.eval`). Its arguments are defined here and
`bench.eval` is imported only when the command runs, so every other command (the workers, the
gateway's stack, the health checks) starts without the `bench` package."""

from __future__ import annotations

import argparse
from typing import Any

PLAN_ITERATIONS = 4000  # per planning attempt in evaluation runs (times the attempt number)
METHODS_HELP = "ours,no-shape,rigid-only,img2act"  # bench.eval.trials.METHODS (a test checks)


def cmd_eval(args: argparse.Namespace) -> int:
    try:
        from bench.eval.run import cmd_eval as run
    except ModuleNotFoundError as exc:
        if exc.name not in ("bench", "bench.eval", "bench.eval.run"):
            raise
        raise SystemExit(
            "hyreach eval needs the `bench` package (part of the hyreach wheel and the "
            "repository); it is not importable here"
        ) from None
    return run(args)


def add_parsers(sub: Any) -> None:
    e = sub.add_parser(
        "eval", help="the evaluation: Tables I-V through the service, scored by truth"
    )
    e.add_argument("--scenes", default="open,obstacle,clutter,holes", help="comma-separated")
    e.add_argument("--methods", default="ours", help=f"comma-separated of {METHODS_HELP}")
    e.add_argument("--trials", type=int, default=11, help="trials per scene and method")
    e.add_argument("--seed", type=int, default=0, help="run seed (scene seeds, goal phrases)")
    e.add_argument(
        "--scene-seeds",
        default="",
        help="scene seeds, e.g. 1000-1007 (development): trial t uses the t-th; overrides --trials",
    )
    e.add_argument("--out", default="out/eval/run", help="trials.jsonl, tables, plots, pictures")
    e.add_argument("--workers", type=int, default=1, help="simulated arms run in parallel")
    e.add_argument("--taus", default="", help="Table IV: also run ours at these taus (e.g. 0,5,12)")
    e.add_argument("--option", action="append", help="a ReachOptions field, KEY=VALUE (repeat)")
    e.add_argument("--url", default=None, help="use this gateway instead of an embedded stack")
    e.add_argument("--api-key", default=None)
    e.add_argument("--ready-timeout", type=float, default=240.0, help="embedded stack start, s")
    e.add_argument(
        "--img2act-models",
        default=None,
        help="per-scene Img2Act checkpoints ({scene} is replaced); default: the committed ones, "
        "workers/control/img2act/checkpoints/{scene}.pt of the installed package",
    )
    e.add_argument(
        "--control-ablation",
        default="out/control/ablation/table_v.json",
        help="Table V's source: the control ablation's JSON",
    )
    e.add_argument(
        "--retry-not-run",
        action="store_true",
        help="run again the trials recorded 'not run' (e.g. an Img2Act model appeared since)",
    )
    e.add_argument(
        "--plan-iterations",
        type=int,
        default=PLAN_ITERATIONS,
        help="RRT* iterations per planning attempt (ReachOptions.plan_iterations) instead of a "
        "time budget, so results do not depend on the machine's load; 0: the service's time "
        "budget",
    )
    e.add_argument("--no-report", action="store_true", help="run trials only")
    e.set_defaults(func=cmd_eval)

"""Entry point of the `hyreach` console script."""

from __future__ import annotations

import argparse
import sys

from clients.cli import (
    control_commands,
    eval_commands,
    img2act_commands,
    perceive_commands,
    plan_commands,
    reach_commands,
    serve_commands,
    sim_commands,
    worker_commands,
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hyreach", description="HyReach: vision-guided reaching for hybrid rigid-soft arms"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    sim_commands.add_parsers(sub)
    control_commands.add_parsers(sub)
    img2act_commands.add_parsers(sub)
    plan_commands.add_parsers(sub)
    perceive_commands.add_parsers(sub)
    worker_commands.add_parsers(sub)
    eval_commands.add_parsers(sub)  # imports bench.eval only when `hyreach eval` runs
    reach_commands.add_parsers(sub)
    serve_commands.add_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return sim_commands.run_guarded(args.func, args)


if __name__ == "__main__":
    sys.exit(main())

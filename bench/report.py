"""Writing benchmark sections into docs/BENCHMARKS.md between named markers."""

from __future__ import annotations

import argparse
import platform
import subprocess
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

DOC = Path(__file__).resolve().parents[1] / "docs" / "BENCHMARKS.md"
HEADER = """# Benchmarks

Every figure below was measured with the command shown above its table, on the project's
reference machine (2 cores, 24 GiB, shared and noisy: medians and ratios are quoted, not means).
Sections are rewritten in place by their benchmark; do not edit between the markers by hand.
"""


def machine_line() -> str:
    """One line naming the machine and the commit measured."""
    try:
        commit = (
            subprocess.run(
                ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
            ).stdout.strip()
            or "unknown"
        )
    except OSError:
        commit = "unknown"
    cpu = platform.processor() or platform.machine()
    return (
        f"_Measured {datetime.now(UTC):%Y-%m-%d %H:%M} UTC on {cpu}, Python "
        f"{platform.python_version()}, commit {commit}._"
    )


def pct(values: list[float] | np.ndarray, q: float) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), q))


def write_section(name: str, body: str, doc: Path = DOC) -> Path:
    """Replace (or append) the section `name` of the benchmarks document."""
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    text = doc.read_text() if doc.exists() else HEADER
    block = f"{begin}\n{body.rstrip()}\n{end}"
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        _, tail = rest.split(end, 1)
        text = head + block + tail
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(text)
    return doc


def section_main(name: str, description: str | None, run: Callable[[bool], str]) -> None:
    """The command line every simple benchmark shares: `--quick`, `--no-write`; prints the
    section and writes it into docs/BENCHMARKS.md."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--quick", action="store_true", help="small counts, for a smoke run")
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args()
    body = run(args.quick)
    print(body)
    if not args.no_write:
        print(f"\nwritten to {write_section(name, body)}")

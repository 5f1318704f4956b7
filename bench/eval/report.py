"""Writing an evaluation's report: DIR/report/tables.md and tables.json, and the figures."""

from __future__ import annotations

import json
from pathlib import Path

from bench.eval.plots import error_plot, path_picture, strip_plot, success_plot
from bench.eval.records import TrialRecord
from bench.eval.tables import Cells, all_tables

STRIP_TRIALS = 4  # trials shown in the tip-camera strip (one per scene first)


def _examples(records: list[TrialRecord]) -> list[TrialRecord]:
    """A few service trials for the strip: the first of each scene, then more."""
    rs = [r for r in records if r.status == "done" and r.job_id]
    first: dict[str, TrialRecord] = {}
    for r in sorted(rs, key=lambda r: (r.trial, r.method != "ours")):
        first.setdefault(r.scene, r)
    picked = list(first.values())
    return (picked + [r for r in rs if r not in picked])[:STRIP_TRIALS]


def write_report(records: list[TrialRecord], out: Path, ablation: Path) -> dict[str, Path]:
    rep = out / "report"
    rep.mkdir(parents=True, exist_ok=True)
    md, data = all_tables(records, ablation)
    paths = {"tables_md": rep / "tables.md", "tables_json": rep / "tables.json"}
    paths["tables_md"].write_text(md)
    paths["tables_json"].write_text(json.dumps(data, indent=2))
    c = Cells(records)
    if records:
        paths["success"] = success_plot(c, rep / "success.png")
        paths["errors"] = error_plot(c, rep / "errors.png")
    ex = _examples(records)
    strip = strip_plot(ex, out, rep / "tip_strip.png")
    if strip is not None:
        paths["strip"] = strip
    for r in ex:
        p = path_picture(r, out, rep / f"path_{r.key.replace('/', '_')}.png")
        if p is not None:
            paths.setdefault("path", p)
    return paths

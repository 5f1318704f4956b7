"""The paper's tables from trial records, as Markdown and JSON: Table I (SR@2cm / SR@Touch per
method and scene), II (Trans. Err with Init. Delta), III (No-Shape vs ours), IV (tau), V
(controller inputs, from the control ablation), plus stage times and failure reasons. Rates
carry k/n and the 95% Wilson interval; errors mean +- std (n)."""

from __future__ import annotations

import json
import re
from collections import Counter
from pathlib import Path
from typing import Any

from bench.eval.records import TrialRecord
from bench.eval.stats import Rate, Spread, spread, wilson
from bench.eval.trials import DEFAULT_TAU

SCENE_ORDER = ("open", "obstacle", "clutter", "holes")
METHOD_ORDER = ("rigid-only", "img2act", "no-shape", "ours")
TAU_BINS = (("0", 0, 0), ("4-6", 4, 6), ("10-15", 10, 15))


def _order(values: set[str], order: tuple[str, ...]) -> list[str]:
    return [v for v in order if v in values] + sorted(values - set(order))


def tau_bin(tau: int) -> str:
    for name, lo, hi in TAU_BINS:
        if lo <= tau <= hi:
            return name
    return str(tau)


def _rate_json(r: Rate) -> dict[str, Any]:
    return {"k": r.k, "n": r.n, "p": r.p if r.n else None, "ci95": [r.lo, r.hi]}


def _spread_json(s: Spread) -> dict[str, Any]:
    return {"mean": s.mean if s.n else None, "std": s.std if s.n else None, "n": s.n}


def fmt_rate(r: Rate) -> str:
    if not r.n:
        return "-"
    return f"{100 * r.p:.0f}% ({r.k}/{r.n}; {100 * r.lo:.0f}-{100 * r.hi:.0f})"


def fmt_spread(s: Spread, digits: int = 2) -> str:
    if not s.n:
        return "-"
    return f"{s.mean:.{digits}f} +- {s.std:.{digits}f} (n={s.n})"


class Cells:
    """Records grouped by (method, tau, scene)."""

    def __init__(self, records: list[TrialRecord]) -> None:
        self.records = records
        self.scenes = _order({r.scene for r in records}, SCENE_ORDER)
        self.methods = _order({r.method for r in records}, METHOD_ORDER)

    def get(
        self, method: str, scene: str, tau: int | str | None = DEFAULT_TAU
    ) -> list[TrialRecord]:
        def ok(r: TrialRecord) -> bool:
            if r.method != method or r.scene != scene:
                return False
            if tau is None or method == "img2act":
                return True
            return r.tau == tau if isinstance(tau, int) else tau_bin(r.tau) == tau

        return [r for r in self.records if ok(r)]

    @staticmethod
    def scored(rs: list[TrialRecord]) -> list[TrialRecord]:
        return [r for r in rs if r.status == "done" and r.scored]

    @staticmethod
    def not_run(rs: list[TrialRecord]) -> str | None:
        """Why a cell was not run, when none of its trials was."""
        if rs and all(r.status == "not_run" for r in rs):
            return rs[0].note or "not run"
        return None

    def rates(self, rs: list[TrialRecord]) -> tuple[Rate, Rate]:
        s = self.scored(rs)
        return wilson(sum(bool(r.sr_2cm) for r in s), len(s)), wilson(
            sum(bool(r.sr_touch) for r in s), len(s)
        )


def _md(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def table_i(c: Cells) -> tuple[str, dict[str, Any]]:
    rows: list[list[str]] = []
    data: dict[str, Any] = {}
    for m in c.methods:
        row = [m]
        for s in c.scenes:
            rs = c.get(m, s)
            why = c.not_run(rs)
            if why:
                no_model = "Img2Act model" in why
                row.append("not run (no model)" if no_model else "not run")
                data[f"{m}/{s}"] = {"not_run": why}
                continue
            a, t = c.rates(rs)
            row.append(f"{fmt_rate(a)} / {fmt_rate(t)}")
            data[f"{m}/{s}"] = {"sr_2cm": _rate_json(a), "sr_touch": _rate_json(t)}
        rows.append(row)
    return _md(["method", *c.scenes], rows), data


def table_ii(c: Cells) -> tuple[str, dict[str, Any]]:
    rows, data = [], {}
    for m in c.methods:
        row = [m]
        for s in c.scenes:
            rs = c.scored(c.get(m, s))
            e = spread([r.trans_err_cm for r in rs])
            d = spread([r.init_delta_cm for r in rs])
            row.append("-" if not e.n else f"{fmt_spread(e)} / {d.mean:.1f}")
            data[f"{m}/{s}"] = {"trans_err_cm": _spread_json(e), "init_delta_cm": _spread_json(d)}
        rows.append(row)
    return _md(["method", *c.scenes], rows), data


def table_iii(c: Cells) -> tuple[str, dict[str, Any]]:
    rows, data = [], {}
    for m in ("no-shape", "ours"):
        for s in c.scenes:
            rs = c.scored(c.get(m, s))
            if not rs:
                continue
            a, t = c.rates(rs)
            rigid = wilson(sum((r.rigid_contacts or 0) > 0 for r in rs), len(rs))
            ex = [r for r in rs if r.rigid_contacts_exec is not None]
            rigid_ex = wilson(sum((r.rigid_contacts_exec or 0) > 0 for r in ex), len(ex))
            soft = spread([r.soft_contacts for r in rs])
            soft_ex = spread([r.soft_contacts_exec for r in rs])
            plan = spread([r.timings_s.get("planning") for r in rs])
            rows.append(
                [
                    m,
                    s,
                    fmt_rate(a),
                    fmt_rate(t),
                    f"{fmt_rate(rigid)} / {fmt_rate(rigid_ex)}",
                    f"{fmt_spread(soft, 1)} / {fmt_spread(soft_ex, 1)}",
                    fmt_spread(plan, 2),
                ]
            )
            data[f"{m}/{s}"] = {
                "sr_2cm": _rate_json(a),
                "sr_touch": _rate_json(t),
                "trials_with_rigid_contact": _rate_json(rigid),
                "trials_with_rigid_contact_executing": _rate_json(rigid_ex),
                "soft_contact_motions": _spread_json(soft),
                "soft_contact_motions_executing": _spread_json(soft_ex),
                "planning_s": _spread_json(plan),
            }
    header = [
        "method",
        "scene",
        "SR@2cm",
        "SR@Touch",
        "trials with rigid contact (reach / execution)",
        "soft-contact motions (reach / execution)",
        "planning (s)",
    ]
    return _md(header, rows), data


def table_self(c: Cells) -> tuple[str, dict[str, Any]]:
    """Self-contact (simulator truth: two of the arm's own links that only a self-collision
    brings together) per method and scene: the trials with any, over the reach and over
    EXECUTING, the motions with one summed, and the link pairs seen; a total row last."""
    rows, data = [], {}
    every: list[TrialRecord] = []

    def row(name: list[str], rs: list[TrialRecord]) -> dict[str, Any]:
        rs = [r for r in rs if r.self_contacts is not None]
        ex = [r for r in rs if r.self_contacts_exec is not None]
        any_ = wilson(sum((r.self_contacts or 0) > 0 for r in rs), len(rs))
        any_ex = wilson(sum((r.self_contacts_exec or 0) > 0 for r in ex), len(ex))
        motions = sum(r.self_contacts or 0 for r in rs)
        pairs = sorted({p for r in rs for p in r.self_pairs})
        rows.append(
            [*name, f"{fmt_rate(any_)} / {fmt_rate(any_ex)}", str(motions), ", ".join(pairs) or "-"]
        )
        return {
            "trials_with_self_contact": _rate_json(any_),
            "trials_with_self_contact_executing": _rate_json(any_ex),
            "self_contact_motions": motions,
            "pairs": pairs,
        }

    for m in c.methods:
        for s in c.scenes:
            rs = c.scored(c.get(m, s, None))
            if rs:
                data[f"{m}/{s}"] = row([m, s], rs)
                every += rs
    data["total"] = row(["all", "all"], every)
    header = ["method", "scene", "trials with self-contact (reach / execution)",
              "self-contact motions", "link pairs"]  # fmt: skip
    return _md(header, rows), data


def table_iv(c: Cells) -> tuple[str, dict[str, Any]]:
    rows, data = [], {}
    bins = _order({tau_bin(r.tau) for r in c.records if r.method == "ours"}, ("0", "4-6", "10-15"))
    for b in bins:
        row = [b]
        for s in c.scenes:
            rs = c.get("ours", s, b)
            a, t = c.rates(rs)
            taus = sorted({r.tau for r in rs})
            row.append(f"{fmt_rate(a)} / {fmt_rate(t)}" + (f" (tau {taus})" if rs else ""))
            data[f"{b}/{s}"] = {"taus": taus, "sr_2cm": _rate_json(a), "sr_touch": _rate_json(t)}
        rows.append(row)
    return _md(["tau", *c.scenes], rows), data


def table_v(ablation: Path, benchmarks: Path = Path("docs/BENCHMARKS.md")) -> tuple[str, Any]:
    """The controller-input ablation: the control ablation's JSON when present, else its
    Markdown table in docs/BENCHMARKS.md (written by bench.control_bench), else missing."""
    if ablation.exists():
        rows = json.loads(ablation.read_text())
        header = list(rows[0]) if rows else []
        return f"Source: `{ablation}`.\n\n" + _md(
            header, [[str(r[h]) for h in header] for r in rows]
        ), rows
    if benchmarks.exists():
        text = benchmarks.read_text()
        m = re.search(
            r"### Input-format ablation \(Table V\)\n(.*?)\n\n(\|.*?)(?:\n\n|\Z)", text, re.S
        )
        if m:
            src = f"Source: `{benchmarks}` (section written by `python -m bench.control_bench`)"
            return f"{src}; {m.group(1).strip()}\n\n{m.group(2)}", {"markdown": m.group(2)}
    return f"missing: no `{ablation}` and no Table V section in `{benchmarks}`", None


def table_times(c: Cells) -> tuple[str, dict[str, Any]]:
    rows, data = [], {}
    for m in c.methods:
        for s in c.scenes:
            rs = [r for r in c.get(m, s) if r.status == "done"]
            if not rs:
                continue
            cols = {k: spread([r.timings_s.get(k) for r in rs])
                    for k in ("reconstructing", "planning", "executing", "total")}  # fmt: skip
            wall = spread([r.wall_s for r in rs])
            rows.append([m, s, *(fmt_spread(v, 1) for v in cols.values()), fmt_spread(wall, 1)])
            data[f"{m}/{s}"] = {k: _spread_json(v) for k, v in cols.items()} | {
                "wall": _spread_json(wall)
            }
    return _md(["method", "scene", "reconstruction (s)", "planning (s)", "execution (s)",
                "total (s)", "wall (s)"], rows), data  # fmt: skip


def table_agreement(c: Cells) -> tuple[str, dict[str, Any]]:
    """Whether the reach's own DONE agrees with the truth score (DONE exactly when SR@2cm),
    over the scored trials and over those that executed a path (the final check ran); false
    DONE is DONE without SR@2cm, missed is SR@2cm without DONE."""
    rows, data = [], {}
    for m in c.methods:
        for s in c.scenes:
            rs = c.scored(c.get(m, s))
            if not rs:
                continue
            ran = [r for r in rs if "executing" in r.timings_s]
            agree = wilson(sum((r.state == "DONE") == bool(r.sr_2cm) for r in rs), len(rs))
            agree_ran = wilson(sum((r.state == "DONE") == bool(r.sr_2cm) for r in ran), len(ran))
            false_done = sum(r.state == "DONE" and not r.sr_2cm for r in rs)
            missed = sum(r.state != "DONE" and bool(r.sr_2cm) for r in rs)
            rows.append([m, s, fmt_rate(agree), fmt_rate(agree_ran), str(false_done), str(missed)])
            data[f"{m}/{s}"] = {
                "agree": _rate_json(agree),
                "agree_executed": _rate_json(agree_ran),
                "false_done": false_done,
                "missed": missed,
            }
    header = ["method", "scene", "DONE agrees with the truth score", "of executed",
              "false DONE", "missed"]  # fmt: skip
    return _md(header, rows), data


def reason_class(r: TrialRecord) -> str:
    """A short failure class for a record."""
    if r.status == "not_run":
        return "not run"
    if r.sr_2cm:
        return "success" if r.state == "DONE" or r.state is None else "SR@2cm but DONE refused"
    text = r.reason.lower()
    for key, label in (
        ("goal seen", "DONE refused: goal off the tip"),
        ("goal not seen in the final", "DONE refused: goal not seen at the end"),
        ("goal not in view", "DONE refused: goal not in view at the end"),
        ("final check failed", "DONE refused: final check failed"),
        ("goal not found", "goal not found"),
        ("no plan", "no plan"),
        ("tip ended", "tip off the plan's end"),
        ("timed out", "timed out"),
        ("worker", "worker error"),
    ):
        if key in text:
            return label
    if r.state == "DONE":
        return "DONE but not SR@2cm (perceived target off, or not visible)"
    return f"{r.failed_stage or r.state}: {r.reason[:50]}"


def table_failures(c: Cells) -> tuple[str, dict[str, Any]]:
    rows, data = [], {}
    for m in c.methods:
        for s in c.scenes:
            rs = c.get(m, s)
            if not rs:
                continue
            counts = Counter(reason_class(r) for r in rs)
            rows.append([m, s, "; ".join(f"{k}: {v}" for k, v in counts.most_common())])
            data[f"{m}/{s}"] = dict(counts)
    return _md(["method", "scene", "outcomes"], rows), data


def all_tables(records: list[TrialRecord], ablation: Path) -> tuple[str, dict[str, Any]]:
    c = Cells(records)
    parts, data = [], {}
    for name, title, fn in (
        ("I", "Table I: SR@2cm / SR@Touch (rate, k/n; 95% Wilson interval, %)", table_i),
        ("II", "Table II: Trans. Err (cm, mean +- std, n) / Init. Delta (cm, mean)", table_ii),
        ("III", "Table III: No-Shape vs ours", table_iii),
        ("IV", "Table IV: ours by tau (SR@2cm / SR@Touch)", table_iv),
        ("self", "Self-contacts over every scored trial (simulator truth)", table_self),
        ("times", "Stage times (s, mean +- std)", table_times),
        ("agreement", "DONE against the truth score (SR@2cm)", table_agreement),
        ("outcomes", "Outcomes by class", table_failures),
    ):
        md, d = fn(c)
        parts.append(f"### {title}\n\n{md}")
        data[name] = d
    md, d = table_v(ablation)
    parts.insert(4, f"### Table V: controller inputs\n\n{md}")
    data["V"] = d
    return "\n\n".join(parts) + "\n", data

"""The agreement table: DONE against the truth score, per method and scene."""

from bench.eval.records import TrialRecord
from bench.eval.tables import Cells, all_tables, reason_class, table_agreement
from bench.eval.trials import trial_plan


def rec(spec, state, sr, executed=True, reason=""):
    timings = {"executing": 3.0} if executed else {"planning": 1.0}
    return TrialRecord.for_spec(
        spec, state=state, sr_2cm=sr, sr_touch=False, scored=True, reason=reason, timings_s=timings
    )


def test_agreement_counts_false_done_and_missed(tmp_path):
    specs = trial_plan(["open"], ["ours"], 4, 0)
    records = [
        rec(specs[0], "DONE", True),
        rec(specs[1], "DONE", False),  # a false DONE
        rec(specs[2], "FAILED", True, reason="goal seen 2.1 cm from the tip"),  # missed
        rec(specs[3], "FAILED", False, executed=False, reason="no plan after 6 attempts"),
    ]
    md, data = table_agreement(Cells(records))
    cell = data["ours/open"]
    assert cell["agree"]["k"] == 2 and cell["agree"]["n"] == 4
    assert cell["agree_executed"]["k"] == 1 and cell["agree_executed"]["n"] == 3
    assert cell["false_done"] == 1 and cell["missed"] == 1
    assert "DONE agrees with the truth score" in md
    assert reason_class(records[2]) == "SR@2cm but DONE refused"
    refused = records[1].model_copy(update={"state": "FAILED", "reason": "goal seen 3.4 cm"})
    assert reason_class(refused) == "DONE refused: goal off the tip"
    text, tables = all_tables(records, tmp_path / "none.json")
    assert "agreement" in tables and "DONE against the truth score" in text

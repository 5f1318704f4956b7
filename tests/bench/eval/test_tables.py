"""The agreement table: DONE against the truth score, per method and scene; the
self-contact table over every scored trial."""

from bench.eval.records import TrialRecord
from bench.eval.tables import Cells, all_tables, reason_class, table_agreement, table_self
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


def test_self_contacts_are_counted_over_every_scored_trial(tmp_path):
    specs = trial_plan(["open", "holes"], ["ours"], 2, 0, taus=[0, 6])
    records = [
        rec(s, "DONE", True).model_copy(update={"self_contacts": 0, "self_contacts_exec": 0})
        for s in specs
    ]
    records[1] = records[1].model_copy(
        update={"self_contacts": 2, "self_contacts_exec": 1, "self_pairs": ["link_2-link_4"]}
    )
    records[2] = records[2].model_copy(update={"self_contacts": None, "self_contacts_exec": None})
    md, data = table_self(Cells(records))
    total = data["total"]
    assert total["trials_with_self_contact"]["k"] == 1
    assert total["trials_with_self_contact"]["n"] == len(records) - 1  # one not known
    assert total["trials_with_self_contact_executing"]["k"] == 1
    assert total["self_contact_motions"] == 2 and total["pairs"] == ["link_2-link_4"]
    assert "| all | all |" in md and "link_2-link_4" in md
    text, tables = all_tables(records, tmp_path / "none.json")
    assert "Self-contacts over every scored trial" in text and "self" in tables

"""The trial plan (seeded, shared by the methods), the trial log and resuming."""

import argparse

from bench.eval.records import TrialLog, TrialRecord
from bench.eval.run import run_eval
from bench.eval.tables import Cells, table_i
from bench.eval.trials import phrasings, scene_seed, trial_plan
from sim_backend.scenes import instantiate, load_scene


def test_plan_is_seeded_and_shared_by_methods():
    a = trial_plan(["open", "holes"], ["ours", "no-shape"], 3, seed=4, taus=[0, 6])
    b = trial_plan(["open", "holes"], ["ours", "no-shape"], 3, seed=4, taus=[0, 6])
    assert a == b
    assert len(a) == 2 * 3 * 3  # ours, no-shape, ours tau 0 (tau 6 is ours' default)
    assert len({s.key for s in a}) == len(a)
    by_trial = {}
    for s in a:
        by_trial.setdefault((s.scene, s.trial), set()).add((s.scene_seed, s.goal_phrase))
    assert all(len(v) == 1 for v in by_trial.values())  # same instance and words per trial
    assert scene_seed(4, "open", 0) != scene_seed(5, "open", 0)
    assert trial_plan(["open"], ["ours"], 3, seed=5) != trial_plan(["open"], ["ours"], 3, seed=4)


def test_phrasings_name_the_goal_several_ways():
    inst = instantiate(load_scene("obstacle"), 0)
    # colour + category ("the blue mug") repeats the name and is listed once
    assert phrasings(inst.goal("blue mug")) == ["the blue mug", "blue mug", "mug", "the blue cup"]
    assert phrasings(inst.goal("orange"))[:3] == ["the orange", "orange", "the orange fruit"]


def _args(out, methods="ours,img2act"):
    return argparse.Namespace(
        scenes="open,holes", methods=methods, trials=2, seed=0, out=str(out), workers=1,
        taus="", option=None, url=None, api_key=None, ready_timeout=5.0,
        img2act_models=str(out / "no_such_model_{scene}.pt"), retry_not_run=False,
    )  # fmt: skip


def test_resume_skips_finished_trials(tmp_path):
    plan = trial_plan(["open", "holes"], ["ours"], 2, 0)
    log = TrialLog(tmp_path)
    for s in plan:  # these trials are finished: no stack may start for them
        log.append(TrialRecord.for_spec(s, state="FAILED", reason="earlier run", scored=True,
                                        sr_2cm=False, sr_touch=False))  # fmt: skip
    before = log.path.read_text()
    records = run_eval(_args(tmp_path))
    assert not (tmp_path / "logs").exists()  # the embedded stack was never started
    assert log.path.read_text().startswith(before)
    new = [r for r in records if r.method == "img2act"]
    assert len(new) == 4 and all(
        r.status == "not_run" and "no Img2Act model" in r.note for r in new
    )
    assert {r.key for r in records} == {s.key for s in plan} | {r.key for r in new}
    again = log.path.read_text()
    run_eval(_args(tmp_path))  # everything is done now: nothing is appended
    assert log.path.read_text() == again


def test_table_i_counts_scored_trials_and_marks_cells_not_run():
    plan = trial_plan(["open"], ["ours", "img2act"], 3, 0)
    recs = []
    for i, s in enumerate(plan):
        if s.method == "img2act":
            recs.append(TrialRecord.for_spec(s, status="not_run", note="no Img2Act model for x"))
        else:
            recs.append(TrialRecord.for_spec(s, scored=True, sr_2cm=i > 1, sr_touch=False))
    md, data = table_i(Cells(recs))
    assert data["ours/open"]["sr_2cm"]["k"] == 2 and data["ours/open"]["sr_2cm"]["n"] == 3
    assert "not run (no model)" in md and "not_run" in data["img2act/open"]

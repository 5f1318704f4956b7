"""A 1-trial-per-scene evaluation through the embedded service (hub, gateway, workers, a
simulated arm serving `truth`): every record is complete and scored from the truth, whether
the reach succeeded or not. Reach options are cut to the minimum to keep it short."""

import argparse
import json

from bench.eval.records import TrialLog
from bench.eval.run import cmd_eval

SCENES = ("open", "obstacle", "clutter", "holes")
QUICK = ["views=4", "explore_rounds=0", "plan_attempts=1", "time_budget=1.5"]


def test_one_trial_per_scene_through_the_service(tmp_path, capsys):
    args = argparse.Namespace(
        scenes=",".join(SCENES), methods="ours", trials=1, seed=0, out=str(tmp_path),
        workers=1, taus="", option=QUICK, url=None, api_key=None, ready_timeout=240.0,
        img2act_models="none_{scene}", no_report=False, retry_not_run=False,
        control_ablation=str(tmp_path / "no_table_v.json"),
    )  # fmt: skip
    assert cmd_eval(args) == 0
    records = TrialLog(tmp_path).load()
    assert sorted(r.scene for r in records) == sorted(SCENES)
    for r in records:
        assert r.status == "done" and r.job_id and r.state in ("DONE", "FAILED"), r
        assert r.scored and r.sr_2cm is not None and r.sr_touch is not None, r
        assert r.trans_err_cm is not None and r.trans_err_cm >= 0
        assert r.init_delta_cm is not None and r.init_delta_cm > 0
        assert r.rigid_contacts is not None and r.soft_contacts is not None
        assert r.visible_pixels is not None and r.timings_s.get("reset") is not None
        assert "EXPLORING" in r.stage_s and r.wall_s > 0
        # SR@2cm needs 2 cm; 50 goal pixels suffice for sight (at close range, where no render
        # shows the goal, its centre ahead of the camera does instead: hyreach.scoring)
        assert not r.sr_2cm or r.trans_err_cm <= 2.0
        assert r.sr_2cm or not (r.trans_err_cm <= 2.0 and r.visible_pixels >= 50)
        assert "events.jsonl" in r.artifacts and "tip_start.png" in r.artifacts
        if r.state == "FAILED":
            assert r.reason and r.failed_stage
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    tables = (tmp_path / "report" / "tables.md").read_text()
    assert out["trials"] == 4 and "Table I" in tables and "| ours |" in tables
    assert (tmp_path / "report" / "success.png").stat().st_size > 1000

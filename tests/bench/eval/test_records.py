"""Trial records from a job's events: stage times, the failed stage, truth scores and the
execution's own contacts; the log ignores a torn last line."""

from bench.eval.records import TrialLog, TrialRecord
from bench.eval.service import record_from_events
from bench.eval.trials import trial_plan
from server.schemas import ReachEvent


def _ev(seq, t, type_, **data):
    return ReachEvent(job_id="j", seq=seq, time=t, type=type_, data=data)


def test_record_from_a_failed_job():
    spec = trial_plan(["open"], ["ours"], 1, 0)[0]
    events = [
        _ev(1, 0.0, "state", state="QUEUED"),
        _ev(2, 1.0, "state", state="EXPLORING"),
        _ev(3, 3.0, "state", state="RECONSTRUCTING"),
        _ev(4, 4.5, "state", state="EXPLORING"),
        _ev(5, 5.0, "state", state="RECONSTRUCTING"),
        _ev(6, 6.0, "state", state="DETECTING"),
        _ev(7, 6.1, "score", phase="executing", available=True, rigid_contacts=1, soft_contacts=2),
        _ev(8, 6.2, "score", phase="end", available=True, visible_pixels=7, rigid_contacts=3,
            soft_contacts=2, max_soft_links=1, rigid_objects=["table"], soft_objects=[]),
        _ev(9, 6.5, "state", state="FAILED", reason="goal not found"),
        _ev(10, 6.5, "final", state="FAILED", reason="goal not found",
            result={"reached": False, "sr_2cm": False, "sr_touch": False, "trans_err_cm": 30.0,
                    "init_delta_cm": 31.0, "rigid_contacts": 3, "soft_contacts": 2,
                    "timings_s": {"reset": 0.2}}),
    ]  # fmt: skip
    r = record_from_events(spec, "arm0", "j", events, wall=7.0, started=0.0)
    assert r.state == "FAILED" and r.failed_stage == "DETECTING" and r.reason == "goal not found"
    assert r.stage_s == {"EXPLORING": 2.5, "RECONSTRUCTING": 2.5, "DETECTING": 0.5}
    assert r.scored and r.sr_2cm is False and r.trans_err_cm == 30.0
    assert (r.rigid_contacts, r.rigid_contacts_exec, r.soft_contacts_exec) == (3, 2, 0)
    assert r.visible_pixels == 7 and r.rigid_objects == ["table"]


def test_self_contact_comes_from_the_score_events():
    spec = trial_plan(["open"], ["ours"], 1, 0)[0]
    base = {"available": True, "rigid_contacts": 0, "soft_contacts": 0}
    end = {**base, "phase": "end", "max_soft_links": 0, "rigid_objects": [], "soft_objects": []}
    final = _ev(9, 6.5, "final", state="DONE", result={"sr_2cm": True, "rigid_contacts": 0})
    events = [
        _ev(1, 0.0, "state", state="EXECUTING"),
        _ev(7, 6.1, "score", phase="executing", **base, self_contacts=1, self_pairs=["a-b"]),
        _ev(8, 6.2, "score", **end, self_contacts=3, self_pairs=["a-b", "link_2-link_4"]),
        final,
    ]
    r = record_from_events(spec, "arm0", "j", events, wall=7.0, started=0.0)
    assert (r.self_contacts, r.self_contacts_exec) == (3, 2)
    assert r.self_pairs == ["a-b", "link_2-link_4"]
    line = TrialRecord.model_validate_json(r.model_dump_json())
    assert line.self_contacts == 3 and line.self_contacts_exec == 2
    # a gateway from before self-contact was scored: the fields stay unknown
    old = [events[0], _ev(7, 6.1, "score", phase="executing", **base),
           _ev(8, 6.2, "score", **end), final]  # fmt: skip
    r = record_from_events(spec, "arm0", "j", old, wall=7.0, started=0.0)
    assert (r.self_contacts, r.self_contacts_exec, r.self_pairs) == (None, None, [])
    assert r.rigid_contacts_exec == 0


def test_log_skips_a_torn_last_line(tmp_path):
    spec = trial_plan(["open"], ["ours"], 1, 0)[0]
    log = TrialLog(tmp_path)
    log.append(TrialRecord.for_spec(spec, state="DONE"))
    with log.path.open("a") as f:
        f.write('{"key": "open/ours/tau6/9", "scene": "op')  # an interrupted write
    assert log.done_keys() == {spec.key}


def test_execution_contacts_count_from_the_first_execution_on():
    """A correction round executes (and marks `executing`) again: the execution's contacts
    still count from the first mark, so the first approach's touches are not lost."""
    spec = trial_plan(["open"], ["ours"], 1, 0)[0]
    base = {"available": True, "soft_contacts": 0}
    end = {**base, "max_soft_links": 0, "rigid_objects": ["crate"], "soft_objects": []}
    events = [
        _ev(1, 0.0, "state", state="QUEUED"),
        _ev(2, 6.1, "score", phase="executing", **base, rigid_contacts=0),
        _ev(3, 7.0, "score", phase="verifying", **base, rigid_contacts=1),
        _ev(4, 8.0, "score", phase="executing", **base, rigid_contacts=1),
        _ev(5, 9.0, "score", phase="end", **end, rigid_contacts=1),
        _ev(6, 9.5, "final", state="DONE", result={"sr_2cm": True, "rigid_contacts": 1}),
    ]
    r = record_from_events(spec, "arm0", "j", events, wall=10.0, started=0.0)
    assert r.rigid_contacts_exec == 1


def test_the_first_rigid_touch_waypoint_is_the_first_executions_that_touched():
    spec = trial_plan(["open"], ["ours"], 1, 0)[0]
    base = {"available": True, "soft_contacts": 0, "rigid_contacts": 1}
    end = {**base, "max_soft_links": 0, "rigid_objects": ["crate"], "soft_objects": []}
    events = [
        _ev(1, 0.0, "state", state="QUEUED"),
        _ev(2, 6.1, "score", phase="executing", **base),
        _ev(3, 7.0, "score", phase="end", **end, rigid_first_waypoint=None),
        _ev(4, 8.0, "score", phase="end", **end, rigid_first_waypoint=7),
        _ev(5, 9.0, "score", phase="end", **end, rigid_first_waypoint=2),
        _ev(6, 9.5, "final", state="DONE", result={"sr_2cm": True, "rigid_contacts": 1}),
    ]
    r = record_from_events(spec, "arm0", "j", events, wall=10.0, started=0.0)
    assert r.rigid_first_waypoint == 7

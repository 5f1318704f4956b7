"""The joint-tracking benchmark on the real simulator: the min-jerk profile keeps the arm on the
line the planner checks, the end-position profile does not."""

from bench.joint_tracking import track


def test_min_jerk_stays_on_the_line_and_target_does_not():
    target, smooth = track("target", 4), track("min-jerk", 4)
    assert max(off for off, _ in target[:-1]) > 0.01  # m: the overshooting motors
    assert max(off for off, _ in smooth[:-1]) < 0.002

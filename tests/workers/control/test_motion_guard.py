"""The closed loop's grid guard (`workers.control.motion_guard`): a move into what perception's
grid says is occupied is not sent; moves in free space are, and the executor holds the previous
command when one is refused."""

from __future__ import annotations

import numpy as np
import pytest

from hyreach import DEFAULT_ARM
from hyreach.backbone import rigid_polyline, tip_pose
from hyreach.scene.schema import Box
from hyreach.wire import WireError, pack
from sim_backend.ground_truth_grid import voxelise
from workers.control.executor import Executor, ExecutorConfig
from workers.control.motion_guard import GuardSpec, MotionGuard
from workers.control.policy import Pose2ActPolicy
from workers.control.safety import RateLimits, SafeCommand
from workers.control.worker import ControlService

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])
TABLE = Box(name="table", position=(0.45, 0.0, -0.02), size=(1.5, 1.2, 0.04))


def swung() -> np.ndarray:
    """HOME with the base joint turned 0.8 rad: the arm sweeps sideways."""
    u = HOME.copy()
    u[0] += 0.8
    return u


def guard_with_block() -> MotionGuard:
    """A 12 cm block where the swung arm's wrist is (and the home arm's is not)."""
    elbow = rigid_polyline(swung()[None], DEFAULT_ARM)[0, -2]
    home_elbow = rigid_polyline(HOME[None], DEFAULT_ARM)[0, -2]
    assert np.linalg.norm(elbow - home_elbow) > 0.25
    block = Box(name="block", position=tuple(elbow), size=(0.12, 0.12, 0.12))
    grid = voxelise([TABLE, block])
    spec = GuardSpec(origin=tuple(grid.origin), voxel=grid.voxel, tau=6)
    return MotionGuard.build(spec, grid.states, DEFAULT_ARM)


def test_a_move_into_an_occupied_voxel_is_not_clear():
    guard = guard_with_block()
    assert guard.clear(HOME, HOME)
    small = HOME.copy()
    small[0] -= 0.02  # away from the block
    assert guard.clear(HOME, small)
    assert not guard.clear(HOME, swung())


def test_the_executor_holds_the_previous_command_when_the_guard_refuses(arm):
    ex = Executor(arm, Pose2ActPolicy.load(), guard=guard_with_block())
    go = SafeCommand(swung(), False, np.zeros(9, bool), np.zeros(9, bool))
    held = ex.guarded(go, HOME)
    assert held.refused and np.array_equal(held.applied, HOME)
    small = HOME.copy()
    small[0] -= 0.02
    ok = SafeCommand(small, False, np.zeros(9, bool), np.zeros(9, bool))
    assert ex.guarded(ok, HOME) is ok
    assert Executor(arm, Pose2ActPolicy.load()).guarded(go, HOME) is go  # no guard: as asked


def test_a_guard_without_its_grid_is_a_clear_error():
    svc = ControlService.__new__(ControlService)  # the request is refused before any arm is used
    spec = GuardSpec(origin=(0.0, 0.0, 0.0), voxel=0.01)
    msg = pack(
        "execute",
        {"arm_id": "arm0", "guard": spec.model_dump()},
        {"waypoints": np.tile(np.eye(4), (1, 1, 1))},
    )
    with pytest.raises(WireError, match="grid_states"):
        svc.execute(msg)


def test_a_refused_move_is_tried_shorter_before_it_is_given_up(arm):
    """Towards the block the whole move (1 rad of the base joint) is refused; a quarter of it
    stops short of the block (which begins 0.3-0.4 rad out) and is sent instead
    (`Executor.guarded_toward`); a move refused at every share is refused."""
    guard = guard_with_block()
    cfg = ExecutorConfig(rate=RateLimits(max_joint_step=2.0))
    ex = Executor(arm, Pose2ActPolicy.load(), cfg, guard=guard)
    far = HOME + np.r_[1.0, np.zeros(8)]
    assert not guard.clear(HOME, far) and not guard.clear(HOME, HOME + 0.5 * (far - HOME))
    cmd = ex.guarded_toward(far, HOME, ex.plan_filter)
    assert not cmd.refused
    np.testing.assert_allclose(cmd.applied, HOME + 0.25 * (far - HOME))
    assert ex.guarded_toward(HOME + np.r_[2.0, np.zeros(8)], HOME, ex.plan_filter).refused


def _tip_and_side() -> tuple[np.ndarray, np.ndarray]:
    """The model's tip (3,) at HOME and a unit direction (3,) across the tip's tangent."""
    T = tip_pose(HOME[None], DEFAULT_ARM)[0]
    side = np.cross(T[:3, 2], [0.0, 0.0, 1.0])
    return T[:3, 3], side / np.linalg.norm(side)


def _guard_with(*boxes: Box) -> MotionGuard:
    grid = voxelise([TABLE, *boxes])
    spec = GuardSpec(origin=tuple(grid.origin), voxel=grid.voxel, tau=6)
    return MotionGuard.build(spec, grid.states, DEFAULT_ARM)


def test_the_soft_segment_is_judged_where_the_tip_sensor_puts_it():
    """A block 5 cm beside the model's tip: holding HOME is clear for the model, but not for a
    segment whose sensed tip sits 4.5 cm towards the block. A block on the model's tip: holding
    is refused for the model (the segment would be inside it), and clear for a segment the
    sensor shows 6 cm away from it. No shift is the model's verdict."""
    tip, side = _tip_and_side()
    beside = _guard_with(Box(name="b", position=tuple(tip + 0.07 * side), size=(0.04,) * 3))
    assert beside.clear(HOME, HOME)
    assert beside.clear(HOME, HOME, np.zeros(3))
    assert not beside.clear(HOME, HOME, 0.045 * side)
    on = _guard_with(Box(name="b", position=tuple(tip), size=(0.04,) * 3))
    assert not on.clear(HOME, HOME)
    assert on.clear(HOME, HOME, -0.06 * side)


def test_the_executor_measures_the_shift_from_the_sensed_tip(arm):
    """`Executor.guarded` with the sensed tip pose: the model's own tip is no shift (the model's
    verdict); a tip sensed 4.5 cm towards a block beside it refuses holding still."""
    tip, side = _tip_and_side()
    guard = _guard_with(Box(name="b", position=tuple(tip + 0.07 * side), size=(0.04,) * 3))
    ex = Executor(arm, Pose2ActPolicy.load(), guard=guard)
    hold = SafeCommand(HOME.copy(), False, np.zeros(9, bool), np.zeros(9, bool))
    T = tip_pose(HOME[None], DEFAULT_ARM)[0]
    assert ex.guarded(hold, HOME, T) is hold
    T_off = T.copy()
    T_off[:3, 3] += 0.045 * side
    assert ex.guarded(hold, HOME, T_off).refused


def test_the_closed_loop_may_use_the_motion_margin_the_planner_kept():
    """A configuration meeting every need but not the motion margin on top (as a planned end
    often is, to the millimetre) may be held and corrected from by the closed loop (sensed
    shift given, dense checks against the plain needs), while an edge of the planner's from it
    is refused (certified with the margin)."""
    from sim_backend.ground_truth_grid import ground_truth_grid
    from sim_backend.scenes import instantiate, load_scene

    grid = ground_truth_grid(instantiate(load_scene("clutter"), 0))
    spec = GuardSpec(origin=tuple(grid.origin), voxel=grid.voxel, tau=6)
    guard = MotionGuard.build(spec, grid.states, DEFAULT_ARM)
    rng = np.random.default_rng(5)
    u = HOME + np.c_[rng.uniform(-0.8, 0.8, (3000, 6)), rng.uniform(0, 60, (3000, 3))]
    plain = guard.checker.check(u, margin=False).feasible
    full = guard.checker.check(u).feasible
    edge = u[plain & ~full]
    assert len(edge) > 0  # some configurations lie in the margin's band
    for q in edge[:5]:
        assert guard.clear(q, q, np.zeros(3))
        assert not guard.clear(q, q)
    np.testing.assert_array_equal(
        guard.checker.check_displaced(u[:400], np.zeros(3), margin=False).feasible, plain[:400]
    )

"""The final check behind DONE (`server.orchestrator.verify`): the verdict from the sensed
end tip and the goal's sightings, and the back-off motion's kinematics."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach import DEFAULT_ARM
from hyreach.backbone import tip_pose
from hyreach.state import CameraView
from server.orchestrator.verify import (
    BACKOFF_M,
    SUCCESS_TOLERANCE_M,
    _look_at_goal,
    assess,
    backoff_actuation,
    cylinder_gap,
    retreat_route,
    turn_allowed,
)
from workers.perception.exploration import camera_of
from workers.perception.messages import Target
from workers.perception.sight_messages import ViewSighting

CAM = DEFAULT_ARM.camera
R = 0.035  # m, the perceived goal radius
HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])


def end_view(cam: np.ndarray) -> CameraView:
    """The end view: camera at `cam` looking along world +x."""
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    T[:3, 3] = cam
    return CameraView(np.zeros((CAM.height, CAM.width, 3), np.uint8), T, CAM.K, 0.0)


def sighting(view: int, centre, area: int = 5000, clipped: bool = False) -> ViewSighting:
    return ViewSighting(
        view=view,
        box=(0, 0, 10, 10),
        score=0.9,
        area_px=area,
        clipped=clipped,
        centre_px=(160.0, 120.0),
        radius_deg=20.0,
        off_axis_deg=0.0,
        centre_m=None if centre is None else tuple(centre),
    )


TIP = np.array([0.5, 0.0, 0.3])
CAM_AT = TIP + np.array([0.005, 0.0, 0.0])  # the camera 5 mm ahead of the tip


def test_a_goal_located_within_2cm_ahead_is_done():
    centre = TIP + np.array([0.012 + R, 0.0, 0.0])  # 1.2 cm off the surface
    v = assess(TIP, end_view(CAM_AT), R, [None, sighting(1, centre)])
    assert v.reached and v.reason == ""
    assert abs(v.evidence["surface_gap_m"] - 0.012) < 1e-9 and v.evidence["ahead"]
    assert v.evidence["located_from"] == "backed_off"


def test_a_goal_seen_3_4cm_off_refuses_done_with_the_distance():
    # the case: the path ended on the perceived target, the goal is 3.4 cm away
    centre = TIP + np.array([0.02 + R, 0.027, 0.0])
    v = assess(TIP, end_view(CAM_AT), R, [None, sighting(1, centre)])
    gap = np.linalg.norm(centre - TIP) - R
    assert gap > SUCCESS_TOLERANCE_M and not v.reached
    assert (
        v.reason
        == f"goal seen {100 * gap:.1f} cm from the tip (more than 1.5 cm) in the final tip view"
    )


def test_an_unseen_goal_refuses_done():
    v = assess(TIP, end_view(CAM_AT), R, [None, None])
    assert not v.reached and v.reason == "goal not seen in the final tip views"
    # a clipped final view alone does not locate it either
    v = assess(
        TIP, end_view(CAM_AT), R, [sighting(0, TIP + np.array([0.04, 0, 0]), clipped=True), None]
    )
    assert not v.reached and v.reason == "goal not seen in the final tip views"


def test_a_goal_touched_slightly_off_axis_is_in_view():
    # the camera at the surface, the centre 25 degrees below the axis: it fills the view
    d = R + 0.001
    centre = CAM_AT + d * np.array([np.cos(0.44), 0.0, -np.sin(0.44)])
    v = assess(CAM_AT - [0.005, 0, 0], end_view(CAM_AT), R, [None, sighting(1, centre)])
    assert v.reached and v.evidence["ahead"] and v.evidence["off_axis_deg"] > 20


def test_a_goal_close_but_behind_the_camera_axis_refuses_done():
    centre = TIP + np.array([-0.02, -(R + 0.01), 0.0])  # beside and behind the tip
    v = assess(TIP, end_view(CAM_AT), R, [None, sighting(1, centre)])
    assert v.evidence["surface_gap_m"] < SUCCESS_TOLERANCE_M and not v.evidence["ahead"]
    assert not v.reached and "not in view" in v.reason


def test_a_goal_filling_the_final_view_is_in_view_even_if_located_beside():
    # a cube located too near by its size (radius off): the end view itself shows it
    centre = TIP + np.array([-0.02, -(R + 0.01), 0.0])
    filled = sighting(0, None, area=76000, clipped=True)
    v = assess(TIP, end_view(CAM_AT), R, [filled, sighting(1, centre)])
    assert v.reached and v.evidence["seen_in_final"] and not v.evidence["ahead"]


def test_an_unclipped_final_view_locates_the_goal_without_backing_off():
    centre = TIP + np.array([0.013 + R, 0.0, 0.0])
    v = assess(TIP, end_view(CAM_AT), R, [sighting(0, centre), None])
    assert v.reached and v.evidence["located_from"] == "final"


@settings(max_examples=20, deadline=None)
@given(
    q=st.lists(st.floats(-0.4, 0.4), min_size=6, max_size=6),
    p=st.lists(st.floats(0.0, 60.0), min_size=3, max_size=3),
    distance=st.floats(0.01, 0.06),
)
def test_backing_off_translates_the_tip_along_its_axis(q, p, distance):
    u = HOME + np.r_[q, p]
    T = tip_pose(u[None], DEFAULT_ARM)[0]
    u_back = backoff_actuation(u, T, distance, DEFAULT_ARM)
    if u_back is None:  # near a singularity: refused, never a wild motion
        return
    assert np.abs(u_back[:6] - u[:6]).max() <= 0.5
    T_back = tip_pose(u_back[None], DEFAULT_ARM)[0]
    assert np.allclose(u_back[6:], u[6:])  # the pressures stay: the soft shape is kept
    assert np.linalg.norm(T_back[:3, 3] - (T[:3, 3] - distance * T[:3, 2])) < 1e-3
    assert np.abs(T_back[:3, :3] - T[:3, :3]).max() < 1e-4


def test_a_non_round_goal_is_held_to_its_bearing_not_its_size():
    """A mug's silhouette size says little of its range (the perceived radius is its enclosing
    sphere's): the sighting's ray must pass by the perceived centre, which the gap is then
    measured to; a sighting whose ray misses it refuses DONE."""
    perceived = TIP + np.array([0.012 + R, 0.0, 0.0])
    back = CAM_AT - np.array([0.05, 0.0, 0.0])
    far_on_the_line = TIP + np.array([0.09, 0.0, 0.0])  # the size-based range is wrong
    v = assess(
        TIP,
        end_view(CAM_AT),
        R,
        [None, sighting(1, far_on_the_line)],
        perceived=perceived,
        round_goal=False,
        cameras=[CAM_AT, back],
    )
    assert v.reached and abs(v.evidence["surface_gap_m"] - 0.012) < 1e-9
    assert v.evidence["bearing_miss_m"] < 1e-9
    aside = TIP + np.array([0.09, 0.15, 0.0])  # seen well off the located goal's line
    v = assess(
        TIP,
        end_view(CAM_AT),
        R,
        [None, sighting(1, aside)],
        perceived=perceived,
        round_goal=False,
        cameras=[CAM_AT, back],
    )
    assert not v.reached and "off the located goal's line" in v.reason
    # a round goal keeps its size-based range: 9 cm away is refused
    v = assess(TIP, end_view(CAM_AT), R, [None, sighting(1, far_on_the_line)], perceived=perceived)
    assert not v.reached


def test_a_non_round_goal_is_ranged_to_its_surface_points():
    """A banana lying across the view: its enclosing sphere (radius 7 cm) puts the tip inside
    it, but the nearest of its reconstructed points is 2.5 cm away: refused, with that gap;
    points 1 cm away: DONE."""
    perceived = TIP + np.array([0.03, 0.0, 0.0])  # within the enclosing sphere of the tip
    back = CAM_AT - np.array([0.05, 0.0, 0.0])
    side = np.stack([np.full(21, 0.025), np.linspace(-0.06, 0.06, 21), np.zeros(21)], 1)
    for off, reached in ((0.025, False), (0.01, True)):
        pts = TIP + side * np.array([off / 0.025, 1.0, 1.0])
        v = assess(
            TIP,
            end_view(CAM_AT),
            0.07,
            [None, sighting(1, perceived)],
            perceived=perceived,
            round_goal=False,
            cameras=[CAM_AT, back],
            surface=pts,
        )
        assert v.reached is reached
        assert abs(v.evidence["surface_gap_m"] - off) < 1e-9
        assert v.evidence["gap_to"] == "surface points"


def test_backing_off_along_the_plan_stops_once_the_camera_is_clear_of_the_goal():
    """View B from the plan's configurations: back only as far as the first one whose camera
    is BACKOFF_M off the goal (farther back the path's turns hide the goal), never the end
    configuration alone, all of them when none is far enough."""
    steps = [HOME + np.r_[0.0, -0.03 * k, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] for k in range(6)]
    cams = camera_of(np.array(steps), DEFAULT_ARM)[:, :3, 3]
    radius = 0.03
    goal = cams[0] + radius * (cams[0] - cams[1]) / np.linalg.norm(cams[0] - cams[1])
    gaps = np.linalg.norm(cams - goal, axis=1) - radius
    assert gaps[0] < 0.01 and gaps[-1] > BACKOFF_M  # the camera on the goal, then backing off
    route = retreat_route(np.array(steps), goal, radius)
    first_clear = int(np.argmax(gaps[1:] >= BACKOFF_M)) + 1
    assert len(route) == first_clear + 1 >= 2
    np.testing.assert_allclose(route, steps[: first_clear + 1])
    assert len(retreat_route(np.array(steps), goal, radius=1.0)) == len(steps)


def test_backing_off_from_the_end_judges_the_segment_where_its_tip_is_sensed():
    """`_clear_move` with the sensed shift, as the moves from the end pose are checked: with a
    block 5 cm beside the model's tip, staying put is clear for the model and not for a segment
    whose tip the sensor shows 4.5 cm towards the block."""
    from types import SimpleNamespace

    from hyreach.scene.schema import Box
    from server.orchestrator.verify import _clear_move
    from server.schemas import ReachOptions
    from sim_backend.ground_truth_grid import voxelise
    from workers.perception.messages import Target

    T = tip_pose(HOME[None], DEFAULT_ARM)[0]
    side = np.cross(T[:3, 2], [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    block = Box(name="b", position=tuple(T[:3, 3] + 0.07 * side), size=(0.04,) * 3)
    table = Box(name="table", position=(0.45, 0.0, -0.02), size=(1.5, 1.2, 0.04))
    grid = voxelise([table, block])
    ctx = SimpleNamespace(request=SimpleNamespace(options=ReachOptions()), memo={}, job_id="t")
    goal = Target(label="g", position=(0.2, 0.4, 0.1), radius=0.03, confidence=1.0, n_views=2,
                  n_points=10)  # fmt: skip
    assert _clear_move(ctx, grid, goal, HOME, HOME)
    assert _clear_move(ctx, grid, goal, HOME, HOME, np.zeros(3))
    assert not _clear_move(ctx, grid, goal, HOME, HOME, 0.045 * side)


def test_a_back_off_may_start_inside_the_motion_margin():
    """The closed loop's last corrections can leave the end pose nearer an obstacle than the
    planner's motion margin, though clear by the needs a certified edge keeps: a move from
    there is judged by those needs (the base turning the elbow towards a block in small steps
    passes through poses inside the margin but not inside the needs), and refused once the
    pose is inside them."""
    from types import SimpleNamespace

    from hyreach.backbone import rigid_polyline
    from hyreach.scene.schema import Box
    from server.orchestrator.verify import _clear_move, job_checker
    from server.schemas import ReachOptions
    from sim_backend.ground_truth_grid import voxelise

    elbow = rigid_polyline(HOME[None], DEFAULT_ARM)[0, 2]
    turn = np.radians(60.0)  # the block where the elbow is after the base turns this far
    c, s_ = np.cos(turn), np.sin(turn)
    at = (c * elbow[0] - s_ * elbow[1], s_ * elbow[0] + c * elbow[1], elbow[2])
    table = Box(name="table", position=(0.45, 0.0, -0.02), size=(1.5, 1.2, 0.04))
    grid = voxelise([table, Box(name="b", position=at, size=(0.06, 0.06, 0.06))])
    goal = Target(label="g", position=(0.2, 0.4, 0.1), radius=0.03, confidence=1.0, n_views=2,
                  n_points=10)  # fmt: skip
    ctx = SimpleNamespace(request=SimpleNamespace(options=ReachOptions()), memo={}, job_id="t")
    checker = job_checker(ctx, grid, goal)
    seen = {"clear": 0, "margin only": 0, "inside the needs": 0}
    for step in np.arange(0.0, turn, 0.002):  # the base turns the elbow towards the block
        u = HOME.copy()
        u[0] += step
        margined = bool(checker.check(u[None]).feasible[0])
        plain = bool(checker.check(u[None], margin=False).feasible[0])
        assert margined <= plain
        assert _clear_move(ctx, grid, goal, u, u, np.zeros(3)) == plain
        seen["clear" if margined else "margin only" if plain else "inside the needs"] += 1
    assert all(seen.values()), seen


def test_an_upright_goal_is_ranged_to_its_cylinder_not_its_seen_side():
    """A mug the exploration saw from the far side, met by the tip on the near one: the
    nearest of its reconstructed points is 9 cm away, its perceived cylinder 1 cm: DONE,
    ranged to the cylinder; 2 cm off the cylinder: refused."""
    back = CAM_AT - np.array([0.05, 0.0, 0.0])
    radius, half_height = 0.04, 0.05
    far = np.stack([np.full(21, radius), np.linspace(-0.03, 0.03, 21), np.zeros(21)], 1)
    for off, reached in ((0.01, True), (0.02, False)):
        axis = TIP + np.array([radius + off, 0.0, 0.0])  # the mug stands ahead of the tip
        v = assess(
            TIP,
            end_view(CAM_AT),
            radius,
            [None, sighting(1, axis)],
            perceived=axis,
            round_goal=False,
            cameras=[CAM_AT, back],
            surface=axis + far,
            half_height=half_height,
        )
        assert v.evidence["gap_to"] == "upright cylinder"
        assert abs(v.evidence["surface_gap_m"] - off) < 1e-9
        assert v.reached is reached, v.reason


def test_the_cylinder_gap_is_zero_inside_and_euclidean_past_the_rim():
    c = np.array([0.8, 0.0, 0.05])
    for off, gap in (((0.01, 0.0, 0.02), 0.0), ((0.07, 0.0, 0.0), 0.03), ((0.0, 0.0, 0.09), 0.04)):
        assert abs(cylinder_gap(c + np.array(off), c, 0.04, 0.05) - gap) < 1e-12
    assert abs(cylinder_gap(c + np.array([0.07, 0.0, 0.09]), c, 0.04, 0.05) - 0.05) < 1e-12


def test_a_turn_to_face_the_goal_may_move_the_joints_about_as_far_as_the_camera_turns():
    assert turn_allowed(60.0, 0.67)  # obstacle 1003's back-off view, refused at 0.5 rad before
    assert turn_allowed(36.0, 1.07)
    assert turn_allowed(10.0, 0.45)  # small turns keep the old bound
    assert not turn_allowed(10.0, 0.6)  # a joint swinging far for a small look: a wrist flip
    assert not turn_allowed(60.0, 3.0)


@pytest.mark.parametrize("off_deg", [30.0, 60.0])
def test_view_b_turns_to_a_goal_far_off_its_axis(off_deg):
    """From the home posture, a goal `off_deg` off the camera axis (10 cm away): the turned
    camera keeps its place and faces it."""
    T = camera_of(HOME[None], DEFAULT_ARM)[0]
    side = np.cross(T[:3, 2], [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    a = np.radians(off_deg)
    goal = T[:3, 3] + 0.1 * (np.cos(a) * T[:3, 2] + np.sin(a) * side)
    target = Target(
        label="apple", position=tuple(goal), radius=0.03, confidence=1, n_views=3, n_points=9
    )
    turned, how = _look_at_goal(None, None, target, HOME)  # type: ignore[arg-type]
    assert turned is not None, how
    T2 = camera_of(turned[None], DEFAULT_ARM)[0]
    assert np.linalg.norm(T2[:3, 3] - T[:3, 3]) < 0.01
    to_goal = (goal - T2[:3, 3]) / np.linalg.norm(goal - T2[:3, 3])
    assert np.degrees(np.arccos(np.clip(T2[:3, 2] @ to_goal, -1, 1))) < 2.0

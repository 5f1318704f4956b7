"""Points the views agree on: the sphere's own surface is kept, red points put on the board's
rim (stereo's mistake at a hole's edge) are not."""

from __future__ import annotations

import numpy as np

from workers.perception.visibility import ViewDepths, colour_consistent, colour_votes

from . import hole_scene


def test_points_on_the_object_are_kept_and_points_on_the_rim_are_not():
    views, _ = hole_scene.views()
    cloud = hole_scene.cloud()
    depths = ViewDepths(views, cloud)
    ball = cloud.points[np.all(cloud.colors == hole_scene.RED, axis=1)]
    # the part of the sphere the views see through the hole: upper, facing the cameras
    top = ball[(ball[:, 2] > hole_scene.CENTRE[2]) & (ball[:, 0] < hole_scene.CENTRE[0] - 0.01)]
    ys = np.linspace(-0.05, 0.05, 40)
    rim = np.c_[np.full(40, hole_scene.BOARD_X), ys, np.full(40, hole_scene.HOLE_Z[0] - 0.01)]
    assert colour_consistent(top, "red", depths).mean() > 0.8
    assert not colour_consistent(rim, "red", depths).any()
    agree, disagree = colour_votes(rim, "red", depths)
    assert (disagree >= 3).all() and (agree == 0).all()


def test_hidden_points_get_no_vote():
    views, _ = hole_scene.views()
    depths = ViewDepths(views, hole_scene.cloud())
    behind_board = np.array([[hole_scene.BOARD_X + 0.05, 0.2, 0.1]])  # hidden from every view
    agree, disagree = colour_votes(behind_board, "red", depths)
    assert agree[0] == 0 and disagree[0] == 0
    assert colour_consistent(np.zeros((0, 3)), "red", depths).shape == (0,)

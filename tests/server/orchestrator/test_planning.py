"""Where unknown space blocked the planning attempts, gathered into the spots a look-again
round aims at."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from server.orchestrator.planning import SPOT_RADIUS, blocker_spots


def test_the_spot_most_attempts_named_comes_first():
    places = [(0.66, -0.03, 0.45), (0.64, 0.14, 0.33), (0.65, 0.13, 0.34), (0.63, 0.15, 0.32)]
    spots = blocker_spots(places)
    assert len(spots) == 2
    assert np.allclose(spots[0], np.mean(places[1:], axis=0))
    assert spots[1] == places[0]


def test_ties_keep_the_order_the_attempts_named_them():
    assert blocker_spots([(0.5, 0.0, 0.2), (0.5, 0.3, 0.2)]) == [(0.5, 0.0, 0.2), (0.5, 0.3, 0.2)]
    assert blocker_spots([]) == []


coord = st.floats(-1.0, 1.0, allow_nan=False)


@given(st.lists(st.tuples(coord, coord, coord), max_size=12))
def test_every_place_lies_near_one_spot_and_the_spots_count_it_once(places):
    spots = blocker_spots(places)
    assert len(spots) <= len(places)
    for p in places:  # a spot is a mean of places within SPOT_RADIUS of its first one
        assert min(np.linalg.norm(np.subtract(p, s)) for s in spots) <= 2 * SPOT_RADIUS + 1e-9

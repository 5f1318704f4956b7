"""The truth contact tally's self-contact fields default to none, so a tally (or a truth
snapshot) serialised before they existed still reads."""

from hyreach.scoring import ContactTally, TruthSnapshot


def test_a_tally_without_self_contact_fields_reads_as_none():
    old = {"motions": 3, "samples": 40, "rigid_motions": 1, "soft_motions": 0,
           "rigid_samples": 2, "soft_samples": 0, "max_soft_links": 0,
           "rigid_objects": ["table"], "soft_objects": []}  # fmt: skip
    t = ContactTally.model_validate(old)
    assert (t.self_motions, t.self_samples, t.self_pairs) == (0, 0, ())
    assert ContactTally() == ContactTally(self_motions=0, self_samples=0, self_pairs=())
    seen = ContactTally(motions=2, self_motions=1, self_samples=3, self_pairs=("link_2-link_4",))
    assert ContactTally.model_validate_json(seen.model_dump_json()) == seen


def test_a_snapshot_carries_the_pairs_touching_now():
    s = TruthSnapshot(
        goal="ball", tip_position_m=(0, 0, 0), tip_z=(0, 0, 1), goal_centre_m=(1, 0, 0),
        centre_distance_m=1.0, surface_distance_m=0.96, visible_pixels=0,
        camera_surface_distance_m=0.96, goal_ahead=False, tip_contact=False,
        self_now=("link_2-link_4",),
    )  # fmt: skip
    assert TruthSnapshot.model_validate(s.model_dump(mode="json")).self_now == ("link_2-link_4",)
    assert "self_now" in s.model_dump() and s.tally.self_motions == 0

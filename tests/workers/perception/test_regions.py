"""Region proposals: a region too large to be an object (an object of the table's colour joined
to it) is cut along the image's edges into object-sized pieces, when asked to."""

import colorsys

import numpy as np

from workers.perception.detection.regions import propose


def _hsv_rgb(h: float, s: float, v: float) -> np.ndarray:
    return np.array(colorsys.hsv_to_rgb(h / 360, s, v)) * 255


def _brown_box_on_a_brown_table() -> tuple[np.ndarray, np.ndarray]:
    """(240, 320, 3) uint8: a brown table over the lower two thirds, a lighter brown box on it
    touching it, and the box's mask."""
    rng = np.random.default_rng(0)
    img = np.zeros((240, 320, 3))
    img[:] = _hsv_rgb(210, 0.1, 0.9)  # pale wall
    img[80:] = _hsv_rgb(26, 0.6, 0.3)  # table
    box = np.zeros((240, 320), bool)
    box[100:150, 120:180] = True
    img[box] = _hsv_rgb(24, 0.55, 0.45)
    img += rng.normal(0, 2, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8), box


def test_an_object_joined_to_the_table_is_cut_out_only_when_asked():
    img, box = _brown_box_on_a_brown_table()
    plain = propose(img, ("brown",))
    assert not any((r.mask & box).sum() >= 0.5 * r.area for r in plain)  # one region, too large
    cut = propose(img, ("brown",), cut_large=True)
    on = [r for r in cut if (r.mask & box).sum() >= 0.9 * r.area]
    assert len(on) == 1 and (on[0].mask & box).sum() >= 0.9 * box.sum()
    assert all(r.area <= 0.3 * img.shape[0] * img.shape[1] for r in cut)

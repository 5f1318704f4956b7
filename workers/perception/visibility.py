"""What each view sees of the reconstruction, and whether the views agree on a point's colour.

Stereo puts some pixels at the wrong depth where a surface is seen past an edge: pixels of an
object seen through a hole or between leaves get the depth of the hole's rim or of the leaf.
Such a point carries the object's colour from the view that reconstructed it, but it lies on
the occluder, and every other view that sees that spot sees the occluder's colour there. A
point on the object itself shows the object's colour in the views that see it, and is hidden
(behind something nearer in the reconstruction) from the others. So a point is kept as the
object's when the views that see it mostly show the object's colour at it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from hyreach.se3 import Array
from hyreach.state import CameraView
from workers.perception.cloud import PointCloud
from workers.perception.detection.regions import band_mask, to_hsv
from workers.perception.detection.vocabulary import BANDS
from workers.perception.fusion import pixels
from workers.perception.grid_builder import zbuffer

VISIBLE_TOLERANCE = 0.015  # m behind the nearest reconstructed depth at a pixel: still seen
NEAR_WINDOW = 5  # px: the nearest depth is taken over this square (the cloud is sparse)


class ViewDepths:
    """Per view, the nearest reconstructed depth (H, W) m at each pixel (inf where nothing
    projects within `NEAR_WINDOW`) and the pixels of a colour band (H, W), computed on first
    use."""

    def __init__(self, views: list[CameraView], cloud: PointCloud) -> None:
        self.views, self.cloud = views, cloud
        self._near: dict[int, NDArray[np.float64]] = {}
        self._bands: dict[tuple[int, str, int], NDArray[np.bool_]] = {}

    def near(self, i: int) -> NDArray[np.float64]:
        if i not in self._near:
            buf = np.nan_to_num(zbuffer(self.views[i], self.cloud, 1), nan=np.inf)
            self._near[i] = ndimage.minimum_filter(buf, size=NEAR_WINDOW, mode="nearest")
        return self._near[i]

    def in_band(self, i: int, band: str, grow: int = 0) -> NDArray[np.bool_]:
        """Pixels (H, W) of view i in colour `band`, grown by `grow` px."""
        if (i, band, grow) not in self._bands:
            mask = band_mask(to_hsv(self.views[i].rgb), BANDS[band])
            if grow:
                mask = ndimage.binary_dilation(mask, iterations=grow)
            self._bands[i, band, grow] = mask
        return self._bands[i, band, grow]


def colour_votes(
    points: Array, band: str, depths: ViewDepths, grow: int = 1
) -> tuple[NDArray[np.int32], NDArray[np.int32]]:
    """For points (N, 3) m: how many views see each one showing colour `band` there, and how
    many see it showing another colour (beyond `grow` px of any pixel of the band, against
    edge blur). A view sees a point when it projects into its image in front of the camera and
    no nearer than `VISIBLE_TOLERANCE` behind the nearest reconstructed depth at its pixel."""
    agree = np.zeros(len(points), np.int32)
    disagree = np.zeros(len(points), np.int32)
    if len(points) == 0:
        return agree, disagree
    for i, view in enumerate(depths.views):
        idx, r, c, z = pixels(view, points, view.rgb.shape[:2])
        seen = z <= depths.near(i)[r, c] + VISIBLE_TOLERANCE
        idx, r, c = idx[seen], r[seen], c[seen]
        agree[idx] += depths.in_band(i, band)[r, c]
        disagree[idx] += ~depths.in_band(i, band, grow)[r, c]
    return agree, disagree


def colour_consistent(points: Array, band: str, depths: ViewDepths) -> NDArray[np.bool_]:
    """Which points (N, 3) the views agree show colour `band`: no more views see another
    colour at them than see that one (`colour_votes`)."""
    agree, disagree = colour_votes(points, band, depths)
    return disagree <= agree

"""From 2-D detections in several views to one 3-D target.

Each detection selects the cloud points that project inside its mask and lie on the surface the
view sees (within a few millimetres of the nearest point there), and keeps those the other
views agree show the object's colour (`visibility`: stereo puts some of an object's pixels on
the rim of the hole or the leaf in front of it). Detections whose points are within
`merge_distance` of each other are the same object. An object's centre comes from its surface
points when they are many (a sphere fitted to them for round objects, the top face over its
support for upright ones, else the visible centroid pushed back by half the object's radius
along the viewing direction); a compact object seen by fewer points is located from its masks,
occluders allowed for (`sphere_fit`). Its confidence is the mean detection score times the share
of views that saw it, and its size is checked against the category's.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy import ndimage

from hyreach.se3 import Array
from hyreach.state import CameraView
from workers.perception.cloud import PointCloud
from workers.perception.detection.detector import Detection2D
from workers.perception.detection.query import GoalQuery
from workers.perception.detection.regions import band_mask, to_hsv
from workers.perception.detection.vocabulary import BANDS
from workers.perception.fusion import pixels
from workers.perception.shapes import largest_cluster, round_centre, upright_centre
from workers.perception.silhouettes import (
    SilhouetteRay,
    closest_point,
    ray_distance,
    silhouette_ray,
    sphere_from_silhouettes,
)
from workers.perception.sphere_fit import fit_visible_sphere
from workers.perception.visibility import ViewDepths, colour_consistent

# surface points (from 3+ views) enough to locate an object better than its masks do (measured
# on the built-in scenes: masks bleed a pixel or two past a well-lit fruit, which a sphere fit
# to thousands of points does not; fits to about 500 points were 3-5 cm off, for an apple
# behind leaves and one seen through a hole)
WELL_SEEN_POINTS = 1000
COMPACT = ("round", "box")  # shapes a sphere fitted to the masks stands in for
FIT_STARTS = (-0.04, 0.0, 0.04, 0.08)  # m along the viewing direction from the estimate
# the most a mask fit's RMS residual may be (m) for it to stand: a sphere explains the masks of
# an object seen whole or past an occluder to a few micrometres; masks it cannot explain (merged
# with a same-coloured neighbour, or past an occluder the reconstruction missed) leave 0.1 mm or
# more (measured on the built-in scenes)
MAX_FIT_RMS = 1e-4


@dataclass(frozen=True)
class Located:
    """One object hypothesis: centre `position` (3,) m, `radius` m, `confidence` [0, 1], the
    detections (view, index) that support it, its surface points (N, 3), and whether its centre
    is `confirmed` (seen well enough that more views would not move it much: complete
    silhouettes from directions 8 degrees or more apart, or surface points from 3+ views).
    An upright object (located by its top face over its support) has its `half_height` m:
    it is the vertical cylinder of `radius` (horizontal) and that half height; None
    otherwise (the sphere of `radius`)."""

    position: Array
    radius: float
    confidence: float
    support: tuple[tuple[int, int], ...]
    points: Array
    confirmed: bool = False
    half_height: float | None = None


def surface_points(
    view: CameraView, det: Detection2D, cloud: PointCloud, tolerance: float = 0.012
) -> Array:
    """Cloud points (N, 3) of the detected object as this view sees it: points projecting
    inside the detection's mask (eroded by a pixel, against edge bleed), of the detection's
    colour band, and within `tolerance` m of the nearest such point at their pixel (the visible
    side, not points behind it)."""
    if len(cloud) == 0:
        return np.zeros((0, 3))
    mask = ndimage.binary_erosion(det.mask, iterations=1)
    if mask.sum() < 4:
        mask = det.mask
    H, W = mask.shape
    idx, rows, cols, z_all = pixels(view, cloud.points, (H, W))
    z = np.full(len(cloud), np.nan)
    z[idx] = z_all
    flat = rows * W + cols
    inside = mask.reshape(-1)[flat]
    idx, flat = idx[inside], flat[inside]
    if len(idx) == 0:
        return np.zeros((0, 3))
    colours = to_hsv(cloud.colors[idx][None].astype(np.uint8))[0]
    same = band_mask(colours[None], BANDS[det.band])[0]
    idx, flat = idx[same], flat[same]
    if len(idx) == 0:
        return np.zeros((0, 3))
    nearest = np.full(H * W, np.inf)
    np.minimum.at(nearest, flat, z[idx])
    near = ndimage.minimum_filter(nearest.reshape(H, W), size=5, mode="nearest").reshape(-1)
    visible = z[idx] <= near[flat] + tolerance
    return cloud.points[idx[visible]]


def silhouette_radius(view: CameraView, det: Detection2D, depth: float) -> float:
    """The object's radius (m) from the circle enclosing its mask at `depth` m: partial
    occlusion shrinks a mask's area much more than its enclosing circle."""
    ys, xs = np.nonzero(det.mask)
    if len(xs) < 3:
        return 0.0
    (_, _), r_px = cv2.minEnclosingCircle(np.stack([xs, ys], axis=1).astype(np.float32))
    return float(r_px) * depth / float(view.K[0, 0])


def silhouette_half_width(view: CameraView, det: Detection2D, centre: Array) -> float | None:
    """An upright object's horizontal radius (m) from its mask's width across the image of the
    world's vertical through `centre` (3,) world m, at that centre's depth: the upper quartile
    of the mask's widths row by row along that vertical (occlusion and the mask's ragged bottom
    only narrow rows; the top face's ellipse is as wide as the object). None when the mask
    touches the image's border (cut off) or the centre is behind the camera."""
    mask = det.mask
    ys, xs = np.nonzero(mask)
    H, W = mask.shape
    if len(xs) < 20 or xs.min() == 0 or ys.min() == 0 or xs.max() == W - 1 or ys.max() == H - 1:
        return None
    R, t, K = view.T_world_cam[:3, :3], view.T_world_cam[:3, 3], view.K
    ends = (np.asarray(centre, float) + np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.05]]) - t) @ R
    if np.any(ends[:, 2] <= 1e-3):
        return None
    px = ends[:, :2] / ends[:, 2:] * np.array([K[0, 0], K[1, 1]]) + K[:2, 2]
    up = px[1] - px[0]
    if float(np.linalg.norm(up)) < 1e-6:  # looking straight down the vertical
        return None
    up /= np.linalg.norm(up)
    rel = np.stack([xs, ys], axis=1) - px[0]
    along = np.round(rel @ up).astype(np.int64)
    across = rel @ np.array([-up[1], up[0]])
    order = np.argsort(along, kind="stable")
    rows, start = np.unique(along[order], return_index=True)
    lo = np.minimum.reduceat(across[order], start)
    hi = np.maximum.reduceat(across[order], start)
    width = float(np.percentile(hi - lo + 1.0, 75)) if len(rows) >= 3 else 0.0
    return 0.5 * width * float(ends[0, 2]) / float(K[0, 0]) if width > 0 else None


def _upper_quartile(values: list[float]) -> float:
    """The upper quartile of `values` (0 when there are none): occlusion narrows some views'
    silhouettes, never widens them."""
    return float(np.percentile(values, 75)) if values else 0.0


def _centre(
    points: Array,
    scene_points: Array,
    views: list[CameraView],
    seen_from: list[int],
    shape: str,
    radius: float,
    width: float = 0.0,
) -> tuple[Array, float, float, float | None]:
    """Centre, radius (horizontal for upright objects), enclosing radius and half height (m;
    None unless upright) of an object
    from its visible surface points (N, 3) seen from `seen_from` views, given its silhouette
    `radius` (m, 0 when unknown) and, for a cylinder, the horizontal radius its silhouettes'
    widths say (`width`, m, 0 when unknown): a sphere fit for round categories, the top face
    over its support for upright ones (cylinders, boxes), else the visible centroid pushed
    back along the viewing direction by half the radius."""
    core = largest_cluster(points)
    if len(core) > 20:  # trim the farthest 10 % (mask bleed)
        d = np.linalg.norm(core - np.median(core, axis=0), axis=1)
        core = core[d <= np.percentile(d, 90)]
    extent = float(np.percentile(np.linalg.norm(core - core.mean(axis=0), axis=1), 95))
    r = radius if radius > 0 else extent
    view_dir = np.mean([core.mean(axis=0) - views[i].T_world_cam[:3, 3] for i in seen_from], axis=0)
    view_dir /= np.linalg.norm(view_dir) or 1.0
    if shape == "round" and len(core) >= 10:
        return round_centre(core, r, view_dir), r, r, None
    if shape in ("cylinder", "box", "disc"):
        up = upright_centre(core, scene_points, r, width)
        if up is not None:
            centre, r_xy, height = up
            return centre, r_xy, float(np.hypot(r_xy, 0.5 * height)), 0.5 * height
    return core.mean(axis=0) + view_dir * 0.5 * r, r, r, None


def locate(
    query: GoalQuery,
    views: list[CameraView],
    detections: list[list[Detection2D]],
    cloud: PointCloud,
    merge_distance: float = 0.04,
    min_points: int = 8,
) -> list[Located]:
    """Object hypotheses for the query, most confident first; those whose size does not suit
    the category are dropped."""
    items: list[tuple[int, int, Array, float]] = []
    depths = ViewDepths(views, cloud)
    for vi, dets in enumerate(detections):
        for di, det in enumerate(dets):
            pts = surface_points(views[vi], det, cloud)
            pts = pts[colour_consistent(pts, det.band, depths)]
            if len(pts) >= min_points:
                items.append((vi, di, pts, det.score))
    clusters: list[list[int]] = []
    centres: list[Array] = []
    for k, (_, _, pts, _) in enumerate(items):
        c = np.median(pts, axis=0)
        for j, cc in enumerate(centres):
            if np.linalg.norm(cc - c) < merge_distance:
                clusters[j].append(k)
                break
        else:
            clusters.append([k])
            centres.append(c)
    out: list[Located] = []
    lo, hi = query.spec.size
    for members in clusters:
        pts = np.concatenate([items[k][2] for k in members])
        seen = sorted({items[k][0] for k in members})
        sil = 0.0
        for k in members:
            vi, di, vpts, _ = items[k]
            depth = float(
                np.median((vpts - views[vi].T_world_cam[:3, 3]) @ views[vi].T_world_cam[:3, 2])
            )
            sil = max(sil, silhouette_radius(views[vi], detections[vi][di], depth))
        width = 0.0
        if query.spec.shape == "cylinder":
            widths = [
                silhouette_half_width(views[vi], detections[vi][di], np.median(vpts, axis=0))
                for vi, di, vpts, _ in (items[k] for k in members)
            ]
            width = _upper_quartile([w for w in widths if w is not None])
        centre, radius, size, half_height = _centre(
            pts, cloud.points, views, seen, query.spec.shape, sil, width
        )
        confirmed = len(seen) >= 3 and len(pts) >= 30
        if query.spec.shape == "round":
            x, r, sil_ok = refine_round(centre, radius, views, detections)
            confirmed = confirmed or sil_ok
            if not _well_seen(len(seen), len(pts)):
                centre, radius = x, r
            size = radius
        if not lo * 0.6 <= size <= hi * 1.3:
            continue
        score = float(np.mean([items[k][3] for k in members]))
        confidence = score * min(1.0, len(seen) / max(3.0, 0.5 * len(views)))
        support = tuple((items[k][0], items[k][1]) for k in members)
        out.append(Located(centre, radius, confidence, support, pts, confirmed, half_height))
    if not out:
        out = _triangulated(views, detections, lo, hi, query.spec.shape != "elongated")
    if query.spec.shape in COMPACT:  # the masks, occluders allowed for, unless points are many
        for k, t in enumerate(out):
            if _well_seen(len({v for v, _ in t.support}), len(t.points)):
                continue
            fit = fit_masks(t.position, t.radius, views, detections, depths, (lo, hi))
            if fit is not None and fit[2] <= MAX_FIT_RMS:
                out[k] = replace(t, position=fit[0], radius=fit[1], half_height=None)
    out.sort(key=lambda t: -t.confidence)
    if query.spatial and len(out) > 1:
        out = _spatial_order(out, query.spatial)
    return out


def _well_seen(n_views: int, n_points: int) -> bool:
    """Whether an object's surface points locate it better than its masks."""
    return n_views >= 3 and n_points >= WELL_SEEN_POINTS


def _centroid_ray(view: CameraView, det: Detection2D) -> tuple[Array, Array]:
    ys, xs = np.nonzero(det.mask)
    d = view.T_world_cam[:3, :3] @ (np.linalg.inv(view.K) @ np.array([xs.mean(), ys.mean(), 1.0]))
    return view.T_world_cam[:3, 3], d / np.linalg.norm(d)


def _triangulated(
    views: list[CameraView],
    detections: list[list[Detection2D]],
    lo: float,
    hi: float,
    compact: bool,
    tolerance: float = 0.015,
) -> list[Located]:
    """The fallback when no detection has reconstructed points (a smooth object seen by few
    views): the largest set of detections from different views whose enclosing-circle rays pass
    within `tolerance` m of one point, their closest point and the silhouettes' size there; for
    a `compact` object (not elongated: the centre of its silhouette's enclosing circle lies near
    the ray to its centre, as a sphere's does) refined by its complete silhouettes
    (`refine_round`)."""
    items = [
        (vi, di, ray)
        for vi, ds in enumerate(detections)
        for di, d in enumerate(ds)
        if (ray := silhouette_ray(views[vi], d)) is not None
    ]
    sets: list[tuple[float, list[int]]] = []
    for a in range(len(items)):
        for b in range(a + 1, len(items)):
            if items[a][0] == items[b][0]:
                continue
            x = closest_point([items[a][2], items[b][2]], [1.0, 1.0])
            members = [k for k, it in enumerate(items) if ray_distance(x, it[2]) < tolerance]
            if len({items[k][0] for k in members}) >= 2:
                sets.append((float(sum(items[k][2].area for k in members)), members))
    # the set with the most silhouette pixels behind it whose refined point still fits
    for _, members in sorted(sets, key=lambda t: -t[0]):
        rays = [items[k][2] for k in members]
        x = closest_point(rays, [r.area for r in rays])
        if max(ray_distance(x, r) for r in rays) <= tolerance:
            break
    else:
        return []
    radius = float(max(np.linalg.norm(x - r.origin) * np.sin(r.alpha) for r in rays))
    confirmed = False
    if compact:
        x, radius, confirmed = refine_round(x, radius, views, detections)
    if not lo * 0.6 <= radius <= hi * 1.3:
        return []
    seen = {items[k][0] for k in members}
    score = float(np.mean([detections[items[k][0]][items[k][1]].score for k in members]))
    confidence = 0.8 * score * min(1.0, len(seen) / max(3.0, 0.5 * len(views)))
    support = tuple((items[k][0], items[k][1]) for k in members)
    return [Located(x, radius, confidence, support, np.zeros((0, 3)), confirmed)]


def refine_round(
    centre: Array, radius: float, views: list[CameraView], detections: list[list[Detection2D]]
) -> tuple[Array, float, bool]:
    """A round object's centre (3,) and radius (m), and whether complete silhouettes confirm
    them: where its complete silhouettes' rays meet (`sphere_from_silhouettes`) when two or
    more do, else the given estimate. The masks used are those (one per view) whose
    enclosing-circle ray passes within two radii of `centre`."""
    used = _masks_near(centre, radius, views, detections)
    if len(used) < 2:
        return centre, radius, False
    fit = sphere_from_silhouettes([u[2] for u in used])
    if fit is None:
        return centre, radius, False
    x, r, spread = fit
    return x, r, spread >= np.radians(8.0)


def _masks_near(
    centre: Array, radius: float, views: list[CameraView], detections: list[list[Detection2D]]
) -> list[tuple[int, Detection2D, SilhouetteRay]]:
    """Per view, the detection (with its view index and enclosing-circle ray) whose ray passes
    nearest `centre` (3,) m, if within two radii of it."""
    used: list[tuple[int, Detection2D, SilhouetteRay]] = []
    for i, (view, dets) in enumerate(zip(views, detections, strict=True)):
        near = [
            (ray_distance(centre, ray), d, ray)
            for d in dets
            if (ray := silhouette_ray(view, d)) is not None
        ]
        near = [t for t in near if t[0] < 2 * radius]
        if near:
            _, det, ray = min(near, key=lambda t: t[0])
            used.append((i, det, ray))
    return used


def fit_masks(
    centre: Array,
    radius: float,
    views: list[CameraView],
    detections: list[list[Detection2D]],
    depths: ViewDepths,
    size: tuple[float, float],
) -> tuple[Array, float, float] | None:
    """A compact object's centre (3,) m and radius m from its masks near the estimate
    (`centre`, `radius`), occluders allowed for (`sphere_fit.fit_visible_sphere`, radius within
    the category's `size` m), started at the estimate and along the mean viewing direction
    before and beyond it (`FIT_STARTS`), and the fit's RMS residual (m); None with masks in
    fewer than two views."""
    used = _masks_near(centre, max(radius, size[0]), views, detections)
    if len(used) < 2:
        return None
    ray = centre - np.mean([views[i].T_world_cam[:3, 3] for i, _, _ in used], axis=0)
    ray /= np.linalg.norm(ray) or 1.0
    r0 = 0.5 * (size[0] + size[1])
    starts = [(centre + t * ray, r0) for t in FIT_STARTS]
    return fit_visible_sphere(views, [(i, d.mask) for i, d, _ in used], depths, starts, size)


def _spatial_order(found: list[Located], spatial: tuple[tuple[int, int], ...]) -> list[Located]:
    """Among hypotheses at least half as confident as the best, prefer the one furthest along
    the asked world directions ("left" = +y, "top" = +z, seen from the robot)."""
    best = found[0].confidence
    strong = [t for t in found if t.confidence >= 0.5 * best]
    rest = [t for t in found if t.confidence < 0.5 * best]
    strong.sort(key=lambda t: -sum(sign * t.position[axis] for axis, sign in spatial))
    return strong + rest


def ray_hint(
    view: CameraView, det: Detection2D, towards: Array | None = None, distance: float = 0.35
) -> Array | None:
    """Where a detection that could not be located probably is: on the ray through its mask
    centroid, the point closest to `towards` (3,) m (the scene centre ahead of home) when
    given, else `distance` m out, at least 10 cm from the camera; None for an empty mask. (The
    first non-free voxel on the ray is no good: a goal seen through a gap lies past the gap's
    unknown edges.)"""
    if not det.mask.any():
        return None
    c, ray = _centroid_ray(view, det)
    t = distance if towards is None else float((np.asarray(towards) - c) @ ray)
    return c + max(0.1, t) * ray

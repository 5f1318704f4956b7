"""Object proposals from the reconstruction alone, whatever their colour (issue 17).

A colour band finds only objects of the colours it was given; an object of the table's brown
or the wall's white joins its background in the image. In 3-D an object stands off the surface
it rests on. So the cloud (world frame, z up, m) is split into supports and what stands on
them:

1. Supports: horizontal surfaces, the heights where the cloud has a wide layer of points: a
   5 mm height bin whose 1 cm cells, opened by a `SUPPORT_WIDTH` square (a wall or a board
   crosses every bin as a thin line), still cover `SUPPORT_AREA` (a table, a shelf, the top of
   a large box; an object's own top face is smaller).
2. Object points: those above the lowest support, off every support's layer where that
   support has points around them, and off the walls (`walls`: vertical planes whose points
   span at least `WALL_SPAN` and cover it).
3. Objects: blobs of 1 cm cells of those points, joined to their 26 neighbours where their
   colours are alike (`colour_blobs`: two objects side by side are two), of `MIN_POINTS` or
   more, at most `MAX_EXTENT` across (a plant or a board is no object) and not all within
   `WALL_HUG` of a wall (the wall's own noisier points).

Each proposal carries measured attributes: centre, size (its horizontal extents and its height
over its support), the support's level, a colour name from the standard hue circle and
achromatic rules (`colour_name`: not fitted to any scene) relative to the scene's brightest
surfaces (`white_gain`), and a shape class from its extents and profile (`shape_class`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from hyreach.se3 import Array
from workers.perception.cloud import PointCloud

CELL = 0.01  # m: the lattice objects and supports are found on
LAYER = 0.005  # m: height bin of a support's layer
SUPPORT_AREA = 0.015  # m^2 of 1 cm cells a layer must cover to be a support (12 x 12 cm)
SUPPORT_WIDTH = 5  # cells: a support's layer is this wide everywhere (a wall's is a line)
OFF_SUPPORT = 0.008  # m above a support's layer: the object begins
MIN_POINTS = 30
MAX_EXTENT = 0.3  # m: larger blobs are walls, boards or plants, not objects
COLOUR_STEP = 20.0  # CIELAB units (lightness at half weight) between cells of one object
WALL_TOL = 0.015  # m from a wall's plane: the wall's
WALL_SPAN = (0.4, 0.2)  # m a vertical plane's points span (across, up) to be a wall
MAX_WALLS = 3
WALL_CELL = 0.02  # m: the face a wall's points must cover, in cells of this side
WALL_COVER = 0.5  # share of its span's cells a wall's points cover
WALL_HUG = 0.04  # m: a blob all within this of a wall's plane is the wall's
TOP_CAP = 0.15  # of an object's height: its top cap
SPHERE_CAP = 0.8  # a top cap narrower than this share of the footprint is a sphere's
BOX_FILL = 0.87  # hull over least rectangle above which a footprint is a rectangle (disc 0.785)

# The hue circle (deg) in twelve 30-degree sectors, named by the colour words the query reader
# knows; achromatic and dark-orange (brown) colours are told apart by saturation and value.
HUE_NAMES = (
    (15.0, "red"),
    (45.0, "orange"),
    (75.0, "yellow"),
    (105.0, "lime"),
    (165.0, "green"),
    (195.0, "cyan"),
    (255.0, "blue"),
    (285.0, "purple"),
    (345.0, "pink"),
    (360.0, "red"),
)
ACHROMATIC_SATURATION = 0.2  # below: white, grey or black
BLACK_VALUE, WHITE_VALUE = (
    0.2,
    0.5,
)  # of the white-patch value (dev split: shaded whites 0.45-1.0, greys 0.34-0.46)
BROWN_VALUE = 0.6  # an orange or red-orange darker than this is brown
WHITE_PATCH = 99.0  # percentile of the points' brightness that is the light's white


@dataclass(frozen=True)
class ObjectProposal:
    """One object standing on a support: `centre` (3,) m (its footprint's centre, halfway up),
    `size` (3,) m (footprint length >= width, height over its support), `support` m (the level
    it stands on), `colour` (a colour name), `shape` (`shape_class`), `index` (its points'
    indices into the cloud)."""

    centre: Array
    size: Array
    support: float
    colour: str
    shape: str
    index: np.ndarray

    @property
    def n_points(self) -> int:
        return len(self.index)


def colour_name(rgb: Array, gain: float = 1.0) -> str:
    """The colour word for an RGB colour (3,) in 0..255 seen under light that renders white at
    255 / `gain` (`white_gain`): black, white or grey when nearly colourless (by value), brown
    for a dark orange or red-orange, else its hue sector."""
    px = np.clip(np.asarray(rgb, float) * gain, 0, 255).astype(np.uint8).reshape(1, 1, 3)
    h, s, v = cv2.cvtColor(px, cv2.COLOR_RGB2HSV_FULL)[0, 0].astype(float) / 255.0
    hue = (360.0 * h) % 360.0
    if v < BLACK_VALUE:
        return "black"
    if s < ACHROMATIC_SATURATION:
        return "white" if v >= WHITE_VALUE else "grey"
    if 5.0 <= hue < 45.0 and v < BROWN_VALUE:
        return "brown"
    return next(name for top, name in HUE_NAMES if hue < top)


def _fill(xy: Array) -> float:
    """Area of the convex hull of points (N, 2) m over that of its least rectangle: 1 for a
    rectangle, pi / 4 for a disc."""
    if len(xy) < 5:
        return 0.0
    pts = np.round(xy / 0.001).astype(np.int32)
    hull = cv2.convexHull(pts)
    (_, _), (w, h), _ = cv2.minAreaRect(hull)
    return float(cv2.contourArea(hull)) / max(float(w * h), 1.0)


def shape_class(points: Array, support: float) -> tuple[str, Array]:
    """The shape class of an object's points (N, 3) m standing on `support` m, and its size
    (footprint length >= width, height) m: "elongated" (lying: its length over twice its
    width and height; standing it is a cylinder or a box),
    "sphere" when its top cap (the points within `TOP_CAP` of its height below the top) is
    much narrower than its body, else "box" when its top (or, for a flat object, its whole
    footprint) fills its least rectangle, and "disc" (flat) or "cylinder" when it does not."""
    xy = points[:, :2] - points[:, :2].mean(axis=0)
    _, V = np.linalg.eigh(np.cov(xy.T) if len(xy) > 2 else np.eye(2))
    along = xy @ V[:, ::-1]  # major axis first
    lo, hi = np.percentile(along, [2, 98], axis=0)
    length, width = float(hi[0] - lo[0]), float(hi[1] - lo[1])
    top = float(np.percentile(points[:, 2], 98))
    height = max(top - support, 1e-3)
    size = np.array([length, width, height])
    if length > 2.0 * max(width, height):  # lying along its length; a bottle stands
        return "elongated", size
    flat = height < 0.4 * length
    cap = points[:, 2] >= top - max(0.006, TOP_CAP * height)
    if not flat and cap.sum() >= 10:
        cap_lo, cap_hi = np.percentile(along[cap], [2, 98], axis=0)
        if float(np.max(cap_hi - cap_lo)) < SPHERE_CAP * length:
            return "sphere", size
    rect = _fill(xy if flat or cap.sum() < 10 else xy[cap]) > BOX_FILL
    if flat:
        return ("box" if rect else "disc"), size
    return ("box" if rect else "cylinder"), size


def supports(points: Array) -> list[float]:
    """Support levels (m, ascending): heights whose `LAYER` bin of points covers at least
    `SUPPORT_AREA` of `CELL` cells that are `SUPPORT_WIDTH` cells wide everywhere; adjacent
    bins are one surface, at its widest bin."""
    if not len(points):
        return []
    z = points[:, 2]
    bins = np.floor(z / LAYER).astype(np.int64)
    levels: list[tuple[float, int]] = []
    for b in np.unique(bins):
        layer = points[bins == b]
        if len(layer) * CELL**2 < SUPPORT_AREA:  # cannot cover the area
            continue
        cells = np.floor(layer[:, :2] / CELL).astype(np.int64)
        lo = cells.min(axis=0)
        occ = np.zeros(cells.max(axis=0) - lo + 1, bool)
        occ[tuple((cells - lo).T)] = True
        # a surface things stand on, not a wall's or a board's line of cells
        occ = ndimage.binary_closing(occ, np.ones((3, 3), bool))
        occ = ndimage.binary_opening(occ, np.ones((SUPPORT_WIDTH, SUPPORT_WIDTH), bool))
        if occ.sum() * CELL**2 >= SUPPORT_AREA:
            levels.append(((b + 0.5) * LAYER, int(occ.sum())))
    runs: list[list[tuple[float, int]]] = []  # adjacent bins are one surface
    for lv in levels:
        if runs and lv[0] - runs[-1][-1][0] <= 1.5 * LAYER:
            runs[-1].append(lv)
        else:
            runs.append([lv])
    return [max(run, key=lambda x: x[1])[0] for run in runs]  # at its widest bin


def _on_layer(points: Array, level: float) -> np.ndarray:
    """Which points (N,) lie on the layer at `level` m where that layer has points in their
    cell or a neighbouring one (a support does not reach under an object standing beside
    it on a lower one)."""
    near = np.abs(points[:, 2] - level) <= OFF_SUPPORT
    if not near.any():
        return near
    cells = np.floor(points[:, :2] / CELL).astype(np.int64)
    lo = cells[near].min(axis=0) - 1
    shape = cells[near].max(axis=0) - lo + 2
    occ = np.zeros(shape, bool)
    c = cells[near] - lo
    occ[c[:, 0], c[:, 1]] = True
    occ = ndimage.binary_dilation(occ, np.ones((3, 3), bool))
    c = cells - lo
    inside = np.all((c >= 0) & (c < shape), axis=1)
    out = np.zeros(len(points), bool)
    out[inside] = occ[c[inside, 0], c[inside, 1]]
    return near & out


def colour_blobs(points: Array, colors: np.ndarray) -> tuple[np.ndarray, int]:
    """Blob label (N,) of each point (N, 3) m with its colour (N, 3) uint8, and the number of
    blobs: `CELL` cells joined to their 26 neighbours where the two cells' mean colours lie
    within `COLOUR_STEP` of each other in CIELAB, lightness counted at half weight (a lit side
    and a shaded one of one object differ mostly in lightness; two objects touching, in hue)."""
    cells = np.floor(points / CELL).astype(np.int64)
    uniq, cell_of = np.unique(cells, axis=0, return_inverse=True)
    cell_of = cell_of.reshape(-1)
    m = len(uniq)
    rgb = np.zeros((m, 3))
    np.add.at(rgb, cell_of, colors.astype(float))
    rgb /= np.bincount(cell_of, minlength=m)[:, None]
    lab = cv2.cvtColor((rgb / 255.0).astype(np.float32).reshape(1, -1, 3), cv2.COLOR_RGB2Lab)
    lab = lab.reshape(-1, 3) * np.array([0.5, 1.0, 1.0])
    lo = uniq.min(axis=0)
    shape = uniq.max(axis=0) - lo + 1
    lookup = np.full(shape, -1, np.int64)
    lookup[tuple((uniq - lo).T)] = np.arange(m)
    rows, cols = [], []
    for off in np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1])).reshape(3, -1).T:
        if tuple(off) <= (0, 0, 0):  # each neighbour pair once
            continue
        nb = uniq - lo + off
        ok = np.all((nb >= 0) & (nb < shape), axis=1)
        j = np.full(m, -1, np.int64)
        j[ok] = lookup[tuple(nb[ok].T)]
        a = np.flatnonzero(j >= 0)
        b = j[a]
        close = np.linalg.norm(lab[a] - lab[b], axis=1) <= COLOUR_STEP
        rows.append(a[close])
        cols.append(b[close])
    r, c = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(r)), (r, c)), shape=(m, m))
    n, label = connected_components(graph, directed=False)
    return label[cell_of], int(n)


def white_gain(colors: np.ndarray) -> float:
    """The gain that brings the scene's brightest surfaces to white (>= 1): 255 over the
    `WHITE_PATCH` percentile of the points' largest channel (colours (N, 3) uint8). A white
    object under the scene's light renders grey; relative to the brightest surfaces it is
    white again (white-patch colour constancy, on brightness only: hues stay)."""
    if not len(colors):
        return 1.0
    ref = float(np.percentile(np.asarray(colors).max(axis=1), WHITE_PATCH))
    return max(1.0, 255.0 / max(ref, 1.0))


def walls(points: Array, seed: int = 0) -> tuple[np.ndarray, list[tuple[Array, Array]]]:
    """Which points (N, 3) m (off the supports) lie on a wall, and the walls (a point (2,) m
    and the unit normal (2,) of each one's vertical plane): within `WALL_TOL` of a vertical
    plane whose points span at least `WALL_SPAN` (horizontal, vertical) m and cover
    `WALL_COVER` of that span in `WALL_CELL` cells, found greedily (at most `MAX_WALLS`; RANSAC
    over pairs of points, deterministic in `seed`)."""
    rng = np.random.default_rng(seed)
    on = np.zeros(len(points), bool)
    planes: list[tuple[Array, Array]] = []
    for _ in range(MAX_WALLS):
        left = np.flatnonzero(~on)
        if len(left) < 100:
            break
        sample = points[left[rng.choice(len(left), min(len(left), 4000), replace=False)]]
        best, best_n = None, 0
        for _ in range(150):
            a, b = sample[rng.choice(len(sample), 2, replace=False)]
            d = b[:2] - a[:2]
            if np.linalg.norm(d) < 0.05:
                continue
            n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
            k = int((np.abs((sample[:, :2] - a[:2]) @ n) <= WALL_TOL).sum())
            if k > best_n:
                best, best_n = (a[:2], n), k
        if best is None:
            break
        a, n = best
        inl = left[np.abs((points[left, :2] - a) @ n) <= WALL_TOL]
        along = points[inl, :2] @ np.array([-n[1], n[0]])
        span_h = float(np.subtract(*np.percentile(along, [98, 2])))
        span_v = float(np.subtract(*np.percentile(points[inl, 2], [98, 2])))
        if span_h < WALL_SPAN[0] or span_v < WALL_SPAN[1]:
            break
        # a wall's points cover its face; a plane through a row of objects crosses gaps
        face = np.floor(np.stack([along, points[inl, 2]], 1) / WALL_CELL).astype(np.int64)
        cover = len(np.unique(face, axis=0)) * WALL_CELL**2 / (span_h * span_v)
        if cover < WALL_COVER:
            break
        on[inl] = True
        planes.append((a, n))
    return on, planes


def propose_objects(cloud: PointCloud) -> list[ObjectProposal]:
    """The objects standing on the cloud's supports, largest first."""
    P = cloud.points
    levels = supports(P)
    if not levels:
        return []
    gain = white_gain(cloud.colors)
    candidate = P[:, 2] > levels[0] + OFF_SUPPORT
    for lv in levels:
        candidate &= ~_on_layer(P, lv)
    on_wall, planes = walls(P[candidate])
    candidate[np.flatnonzero(candidate)[on_wall]] = False
    idx = np.flatnonzero(candidate)
    if len(idx) < MIN_POINTS:
        return []
    owner, _ = colour_blobs(P[idx], cloud.colors[idx])
    order = np.argsort(owner, kind="stable")
    starts = np.flatnonzero(np.r_[True, np.diff(owner[order]) != 0])
    out = []
    for mine in np.split(idx[order], starts[1:]):
        if len(mine) < MIN_POINTS:
            continue
        pts = P[mine]
        if np.ptp(pts, axis=0).max() > MAX_EXTENT:
            continue
        if any(np.all(np.abs((pts[:, :2] - at) @ normal) <= WALL_HUG) for at, normal in planes):
            continue  # a thin sliver along a wall: its noisier points
        bottom = float(np.percentile(pts[:, 2], 2))
        below = [lv for lv in levels if lv <= bottom + OFF_SUPPORT]
        support = below[-1] if below else bottom
        shape, size = shape_class(pts, support)
        lo_xy, hi_xy = np.percentile(pts[:, :2], [2, 98], axis=0)
        centre = np.r_[0.5 * (lo_xy + hi_xy), support + 0.5 * size[2]]
        colour = colour_name(np.median(cloud.colors[mine], axis=0), gain)
        out.append(ObjectProposal(centre, size, support, colour, shape, mine))
    return sorted(out, key=lambda o: -o.n_points)

"""Perception worker messages (hyreach.wire frames).

Views travel as stacked arrays: `rgb` (V, H, W, 3) uint8, `T_world_cam` (V, 4, 4) float64 (camera
frame: x right, y down, z along the optical axis) and `K` (V, 3, 3) float64 pixels. A point
cloud travels as `points` (N, 3) float32 world metres, `colors` (N, 3) uint8 and `confidence`
(N,) float32 in [0, 1]; a grid as `grid_states` (nx, ny, nz) uint8 with its origin and voxel in
the body. See docs/ZENOH.md for the verbs.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from hyreach.goals import GoalCandidate
from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from hyreach.state import CameraView
from hyreach.wire import WireError, pack, unpack
from workers.perception.cloud import PointCloud

VIEWPOINTS_REQUEST, VIEWPOINTS = "viewpoints_request", "viewpoints"
RECONSTRUCT_REQUEST, RECONSTRUCTION = "reconstruct_request", "reconstruction"
DETECT_REQUEST, DETECTION = "detect_request", "detection"
MAX_VIEWS = 48
MAX_QUERY_CHARS = 200
Vec3 = tuple[float, float, float]
MAX_SURFACE_POINTS = 512  # a target's surface sample (`Target.surface`)
Actuation = tuple[float, float, float, float, float, float, float, float, float]


def _body(model: type[BaseModel], body: object, what: str) -> BaseModel:
    try:
        return model.model_validate(body)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"]) or "body"
        raise WireError(f"invalid {what}: {loc}: {err['msg']}") from None


def _unpack(data: bytes, kind: str) -> tuple[dict[str, object], dict[str, np.ndarray]]:
    got, body, arrays = unpack(data)
    if got != kind:
        raise WireError(f"expected a {kind}, got {got!r}")
    return body, arrays


# ---------------------------------------------------------------- views, clouds, grids as arrays


def views_arrays(views: list[CameraView]) -> dict[str, np.ndarray]:
    """Stack views for the wire: rgb (V, H, W, 3), T_world_cam (V, 4, 4), K (V, 3, 3)."""
    if not views:
        raise WireError("at least one view is needed")
    return {
        "rgb": np.stack([v.rgb for v in views]).astype(np.uint8),
        "T_world_cam": np.stack([v.T_world_cam for v in views]).astype(np.float64),
        "K": np.stack([v.K for v in views]).astype(np.float64),
    }


def views_from_arrays(arrays: dict[str, np.ndarray]) -> list[CameraView]:
    rgb, T, K = arrays.get("rgb"), arrays.get("T_world_cam"), arrays.get("K")
    if rgb is None or T is None or K is None:
        raise WireError("views need the arrays rgb, T_world_cam and K")
    if rgb.ndim != 4 or rgb.shape[-1] != 3 or rgb.dtype != np.uint8:
        raise WireError(f"rgb must be (V, H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    v = rgb.shape[0]
    if not 1 <= v <= MAX_VIEWS:
        raise WireError(f"between 1 and {MAX_VIEWS} views are accepted, got {v}")
    if T.shape != (v, 4, 4) or K.shape != (v, 3, 3):
        raise WireError(f"T_world_cam must be ({v}, 4, 4) and K ({v}, 3, 3)")
    if not (np.all(np.isfinite(T)) and np.all(np.isfinite(K))):
        raise WireError("camera poses and intrinsics must be finite")
    return [CameraView(rgb[i], T[i].astype(float), K[i].astype(float), 0.0) for i in range(v)]


def cloud_arrays(cloud: PointCloud) -> dict[str, np.ndarray]:
    return {
        "points": cloud.points.astype(np.float32),
        "colors": cloud.colors.astype(np.uint8),
        "confidence": cloud.confidence.astype(np.float32),
    }


def cloud_from_arrays(arrays: dict[str, np.ndarray]) -> PointCloud:
    pts, col, conf = arrays.get("points"), arrays.get("colors"), arrays.get("confidence")
    if pts is None or col is None or conf is None:
        raise WireError("a point cloud needs the arrays points, colors and confidence")
    n = pts.shape[0] if pts.ndim == 2 else -1
    if pts.shape != (n, 3) or col.shape != (n, 3) or conf.shape != (n,):
        raise WireError("points (N, 3), colors (N, 3) and confidence (N,) must agree")
    return PointCloud(pts.astype(float), col.astype(np.uint8), conf.astype(np.float32))


def grid_from_arrays(
    arrays: dict[str, np.ndarray], origin: Vec3 | None, voxel: float | None
) -> OccupancyGrid | None:
    states = arrays.get("grid_states")
    if states is None:
        return None
    if states.ndim != 3 or states.dtype != np.uint8 or origin is None or voxel is None:
        raise WireError("grid_states must be (nx, ny, nz) uint8 with grid_origin and grid_voxel")
    return OccupancyGrid(states, np.asarray(origin), voxel)


# ---------------------------------------------------------------------------------- viewpoints


class ViewpointsRequest(BaseModel):
    """Viewpoints to capture next. Without `grid_origin` (and the `grid_states` array) the
    initial set around `home`; with a grid, next-best views that see its unknown cells, avoiding
    the poses already in `visited` (M, 9) (an array)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    home: Actuation
    count: int = Field(6, ge=1, le=24)
    grid_origin: Vec3 | None = None
    grid_voxel: float | None = Field(None, gt=0, le=0.2)
    target_hint: Vec3 | None = Field(None, description="look towards this point, m")


class ViewpointsReply(BaseModel):
    """The viewpoints travel as the array `actuations` (M, 9); `coverage` is each one's
    estimated share of newly seen cells (NBV) or 0 for the initial set."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    coverage: list[float] = Field(default_factory=list)
    timings: dict[str, float] = Field(default_factory=dict)


def encode_viewpoints_request(
    home: Array,
    count: int,
    grid: OccupancyGrid | None = None,
    visited: Array | None = None,
    target_hint: Array | None = None,
) -> bytes:
    body = ViewpointsRequest(
        home=tuple(float(x) for x in home),
        count=count,
        grid_origin=None if grid is None else tuple(grid.origin),
        grid_voxel=None if grid is None else grid.voxel,
        target_hint=None if target_hint is None else tuple(target_hint),
    )
    arrays: dict[str, np.ndarray] = {}
    if grid is not None:
        arrays["grid_states"] = grid.states
    if visited is not None:
        arrays["visited"] = np.asarray(visited, dtype=np.float64).reshape(-1, 9)
    return pack(VIEWPOINTS_REQUEST, body, arrays)


def decode_viewpoints_request(
    data: bytes,
) -> tuple[ViewpointsRequest, OccupancyGrid | None, Array]:
    body, arrays = _unpack(data, VIEWPOINTS_REQUEST)
    req = _body(ViewpointsRequest, body, "viewpoints request")
    assert isinstance(req, ViewpointsRequest)
    grid = grid_from_arrays(arrays, req.grid_origin, req.grid_voxel)
    visited = arrays.get("visited", np.zeros((0, 9)))
    if visited.ndim != 2 or visited.shape[1] != 9:
        raise WireError("visited must be (M, 9) actuations")
    return req, grid, visited.astype(float)


def encode_viewpoints(actuations: Array, coverage: list[float], timings: dict[str, float]) -> bytes:
    body = ViewpointsReply(coverage=coverage, timings=timings)
    return pack(VIEWPOINTS, body, {"actuations": np.asarray(actuations, dtype=np.float64)})


def decode_viewpoints(data: bytes) -> tuple[Array, ViewpointsReply]:
    body, arrays = _unpack(data, VIEWPOINTS)
    rep = _body(ViewpointsReply, body, "viewpoints reply")
    assert isinstance(rep, ViewpointsReply)
    return arrays["actuations"].reshape(-1, 9), rep


# ------------------------------------------------------------------------------- reconstruction


class ReconstructionSettings(BaseModel):
    """How to turn views into a cloud and a grid. Bounds are the workspace box, world metres."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    method: Literal["stereo"] = Field(
        "stereo", description="RGB multi-view stereo; the depth oracle is never served"
    )
    voxel: float = Field(0.01, ge=0.004, le=0.05, description="grid voxel, m")
    lower: Vec3 = (-0.45, -0.65, -0.04)
    upper: Vec3 = (1.2, 0.65, 1.0)
    max_depth: float = Field(1.2, gt=0.1, le=5.0, description="m")
    operator_guarantee: bool = Field(
        False,
        description="space no view ever covered is free: the operator keeps the workspace "
        "outside the scene clear (the simulated arms' setting); off, it stays unknown, which "
        "the planner counts as occupied for the rigid links (a real arm's default)",
    )


class ReconstructRequest(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    settings: ReconstructionSettings = Field(default_factory=ReconstructionSettings)


class ReconstructionReply(BaseModel):
    """The cloud (points, colors, confidence) and the grid (grid_states) are arrays."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    n_points: int
    grid_origin: Vec3
    grid_voxel: float
    counts: dict[str, int] = Field(default_factory=dict, description="voxels per state")
    timings: dict[str, float] = Field(default_factory=dict)


def encode_reconstruct_request(
    views: list[CameraView],
    settings: ReconstructionSettings | None = None,
    visited: Array | None = None,
) -> bytes:
    """`visited` (M, 9): the actuations the arm held while capturing (its body was there, so
    that space is free in the grid)."""
    body = ReconstructRequest(settings=settings or ReconstructionSettings())
    arrays = views_arrays(views)
    if visited is not None:
        arrays["visited"] = np.asarray(visited, dtype=np.float64).reshape(-1, 9)
    return pack(RECONSTRUCT_REQUEST, body, arrays)


def decode_reconstruct_request(
    data: bytes,
) -> tuple[ReconstructRequest, list[CameraView], Array]:
    body, arrays = _unpack(data, RECONSTRUCT_REQUEST)
    req = _body(ReconstructRequest, body, "reconstruct request")
    assert isinstance(req, ReconstructRequest)
    visited = arrays.get("visited", np.zeros((0, 9)))
    if visited.ndim != 2 or visited.shape[1] != 9 or not np.all(np.isfinite(visited)):
        raise WireError("visited must be (M, 9) finite actuations")
    return req, views_from_arrays(arrays), visited.astype(float)


def encode_reconstruction(
    cloud: PointCloud, grid: OccupancyGrid, timings: dict[str, float]
) -> bytes:
    counts = np.bincount(grid.states.ravel(), minlength=3)
    body = ReconstructionReply(
        n_points=len(cloud),
        grid_origin=tuple(grid.origin),
        grid_voxel=grid.voxel,
        counts={"unknown": int(counts[0]), "free": int(counts[1]), "occupied": int(counts[2])},
        timings=timings,
    )
    return pack(RECONSTRUCTION, body, {**cloud_arrays(cloud), "grid_states": grid.states})


def decode_reconstruction(data: bytes) -> tuple[PointCloud, OccupancyGrid, ReconstructionReply]:
    body, arrays = _unpack(data, RECONSTRUCTION)
    rep = _body(ReconstructionReply, body, "reconstruction reply")
    assert isinstance(rep, ReconstructionReply)
    grid = grid_from_arrays(arrays, rep.grid_origin, rep.grid_voxel)
    assert grid is not None
    return cloud_from_arrays(arrays), grid, rep


# ------------------------------------------------------------------------------------ detection


class Detection(BaseModel):
    """One 2-D detection in view `view`: `box` (x0, y0, x1, y1) pixels, `score` in [0, 1]."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    view: int
    box: tuple[int, int, int, int]
    score: float
    label: str
    area_px: int = 0


class Target(BaseModel):
    """The goal object in 3-D: centre `position` (m, world), `radius` (m, of the sphere that
    encloses it), `confidence` [0, 1], from `n_views` views and `n_points` cloud points, a
    sample of which is its `surface`; `confirmed` when more views would not move it much (see
    `workers.perception.localise.Located`)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    label: str
    position: Vec3
    radius: float
    confidence: float
    n_views: int
    n_points: int
    confirmed: bool = False
    surface: tuple[Vec3, ...] = Field(
        (),
        max_length=MAX_SURFACE_POINTS,
        description="up to MAX_SURFACE_POINTS of the object's reconstructed surface points "
        "(m, world): where the tip meets a box, a mug or a banana, which its enclosing sphere "
        "does not say",
    )
    bands: tuple[str, ...] = Field(
        (),
        max_length=16,
        description="the colour bands its detections were found in (workers.perception."
        "detection.vocabulary.BANDS): what the goal looked like, for the close-up views",
    )
    half_height: float | None = Field(
        None,
        gt=0,
        le=0.5,
        description="an upright object's half height, m (located by its top face over its "
        "support): it is the vertical cylinder of `radius` and this half height; None: the "
        "sphere of `radius`",
    )


class DetectRequest(BaseModel):
    """Find `query` in the views (arrays rgb, T_world_cam, K) and locate it with the cloud
    (points, colors, confidence) and grid (grid_states) of their reconstruction."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    query: str = Field(min_length=1, max_length=MAX_QUERY_CHARS)
    grid_origin: Vec3 | None = None
    grid_voxel: float | None = Field(None, gt=0, le=0.2)
    towards: Vec3 = Field((0.0, 0.0, 0.3), description="rank approaches facing this point, m")
    candidates: int = Field(4, ge=1, le=16)

    @field_validator("query")
    @classmethod
    def _text(cls, v: str) -> str:
        if not v.strip():
            raise ValueError("the goal text is blank")
        if any(ord(c) < 32 and c not in "\t\n" for c in v):
            raise ValueError("the goal text contains control characters")
        return v


class DetectionReply(BaseModel):
    """`found` false means the object is not in these views: no target, no candidates.
    Candidates come at two stand-offs: `candidates` (SR@2cm stand-off) then `touch`."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    found: bool
    query: str
    label: str = ""
    target: Target | None = None
    candidates: list[GoalCandidate] = Field(default_factory=list)
    touch: list[GoalCandidate] = Field(default_factory=list)
    detections: list[Detection] = Field(default_factory=list)
    hint: Vec3 | None = Field(
        None,
        description="where further views should look (m, for target_hint): the goal was seen but"
        " not located, or located but not confirmed; None when more views would not help",
    )
    runner_up: Target | None = Field(
        None, description="the next most confident object that fits the query (no surface)"
    )
    margin: float | None = Field(
        None, description="the target's confidence less the runner-up's (None: no runner-up)"
    )
    ambiguous: bool = Field(
        False,
        description="the runner-up is nearly as confident as the target (at least "
        "AMBIGUOUS_SHARE of it): the text may mean either; reported, not acted on",
    )
    timings: dict[str, float] = Field(default_factory=dict)


AMBIGUOUS_SHARE = 0.8  # runner-up confidence / target confidence at which a query is ambiguous


def encode_detect_request(
    query: str,
    views: list[CameraView],
    cloud: PointCloud,
    grid: OccupancyGrid,
    candidates: int = 4,
    towards: Array | None = None,
) -> bytes:
    body = DetectRequest(
        query=query,
        grid_origin=tuple(grid.origin),
        grid_voxel=grid.voxel,
        candidates=candidates,
        **({} if towards is None else {"towards": tuple(towards)}),
    )
    arrays = {**views_arrays(views), **cloud_arrays(cloud), "grid_states": grid.states}
    return pack(DETECT_REQUEST, body, arrays)


def decode_detect_request(
    data: bytes,
) -> tuple[DetectRequest, list[CameraView], PointCloud, OccupancyGrid]:
    body, arrays = _unpack(data, DETECT_REQUEST)
    req = _body(DetectRequest, body, "detect request")
    assert isinstance(req, DetectRequest)
    grid = grid_from_arrays(arrays, req.grid_origin, req.grid_voxel)
    if grid is None:
        raise WireError("a detect request needs the reconstruction's grid_states")
    return req, views_from_arrays(arrays), cloud_from_arrays(arrays), grid


def encode_detection(reply: DetectionReply) -> bytes:
    return pack(DETECTION, reply)


def decode_detection(data: bytes) -> DetectionReply:
    body, _ = _unpack(data, DETECTION)
    rep = _body(DetectionReply, body, "detection reply")
    assert isinstance(rep, DetectionReply)
    return rep

"""Messages of the perception worker's `sight` verb (hyreach.wire frames): the goal in the tip
views taken at the end of a reach, located from each view alone (`workers.perception.sighting`).

Request `sight_request`: body query, radius (m, the perceived goal's), expected (3,) world m
(the perceived centre, to choose among detections); arrays the views (rgb, T_world_cam, K as in
`workers.perception.messages`). Reply `sighting`: body one entry per view (None where the goal
is not detected) and timings. See docs/ZENOH.md.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from hyreach.se3 import Array
from hyreach.state import CameraView
from hyreach.wire import WireError, pack
from workers.perception.messages import (
    MAX_QUERY_CHARS,
    Vec3,
    _body,
    _unpack,
    views_arrays,
    views_from_arrays,
)
from workers.perception.sighting import Sighting

SIGHT_REQUEST, SIGHTING = "sight_request", "sighting"
MAX_SIGHT_VIEWS = 8


class SightRequest(BaseModel):
    """Find `query` in the views and locate it from each, as a goal of `radius` m; `expected`
    (m, world) picks among several detections."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    query: str = Field(min_length=1, max_length=MAX_QUERY_CHARS)
    radius: float = Field(gt=0, le=0.3, description="m")
    expected: Vec3 | None = Field(None, description="the perceived goal centre, world m")
    bands: tuple[str, ...] = Field(
        (),
        max_length=16,
        description="the colour bands the goal was found in (Target.bands): a region filling a "
        "view counts as the goal only in these; empty: the query's",
    )


class ViewSighting(BaseModel):
    """The goal in view `view`: detection `box` (x0, y0, x1, y1) px, `score`, `area_px`; its
    silhouette's cone (axis pixel `centre_px`, angular radius `radius_deg`; fitted to the
    outline when `clipped` at the image border); `off_axis_deg` from the optical axis;
    `centre_m` the goal centre it implies (world m; None without a cone)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    view: int
    box: tuple[int, int, int, int]
    score: float
    area_px: int
    clipped: bool
    centre_px: tuple[float, float]
    radius_deg: float
    off_axis_deg: float
    centre_m: Vec3 | None = None

    @classmethod
    def of(cls, s: Sighting) -> ViewSighting:
        return cls(
            view=s.view,
            box=s.box,
            score=round(s.score, 4),
            area_px=s.area_px,
            clipped=s.clipped,
            centre_px=(round(s.centre_px[0], 2), round(s.centre_px[1], 2)),
            radius_deg=round(s.radius_deg, 3),
            off_axis_deg=round(s.off_axis_deg, 3),
            centre_m=None if s.centre_m is None else tuple(float(x) for x in s.centre_m),
        )


class SightReply(BaseModel):
    """Per request view, its sighting or None (the goal not detected there)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    query: str
    sightings: list[ViewSighting | None] = Field(default_factory=list)
    timings: dict[str, float] = Field(default_factory=dict)


def encode_sight_request(
    query: str,
    views: list[CameraView],
    radius: float,
    expected: Array | None = None,
    bands: tuple[str, ...] = (),
) -> bytes:
    body = SightRequest(
        query=query,
        radius=radius,
        expected=None if expected is None else tuple(float(x) for x in expected),
        bands=bands,
    )
    return pack(SIGHT_REQUEST, body, views_arrays(views))


def decode_sight_request(data: bytes) -> tuple[SightRequest, list[CameraView]]:
    body, arrays = _unpack(data, SIGHT_REQUEST)
    req = _body(SightRequest, body, "sight request")
    assert isinstance(req, SightRequest)
    views = views_from_arrays(arrays)
    if len(views) > MAX_SIGHT_VIEWS:
        raise WireError(f"at most {MAX_SIGHT_VIEWS} views are sighted at once, got {len(views)}")
    return req, views


def encode_sighting(reply: SightReply) -> bytes:
    return pack(SIGHTING, reply)


def decode_sighting(data: bytes) -> SightReply:
    body, _ = _unpack(data, SIGHTING)
    rep = _body(SightReply, body, "sighting reply")
    assert isinstance(rep, SightReply)
    return rep


__all__ = [
    "SIGHTING",
    "SIGHT_REQUEST",
    "SightReply",
    "SightRequest",
    "ViewSighting",
    "decode_sight_request",
    "decode_sighting",
    "encode_sight_request",
    "encode_sighting",
]

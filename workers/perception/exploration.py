"""Exploration viewpoints: where the tip camera looks before the scene is known.

The initial set is a small grid of camera positions in the plane across the home view direction,
each camera turned towards a fixation point ahead of home, so neighbouring views make stereo
pairs with a few centimetres of baseline. All stay inside the home region (a ball of
`ExplorationSettings.region` metres around the home camera, which the operator keeps clear, as
the paper's arm "explores a small region around its home position"), so they are collision-safe
by construction and reachable (solved by IK on the rigid chain, the soft segment unpressurised,
within joint limits). When the goal is not found, `next_best_views` ranks candidate viewpoints in
a wider region by how many unknown grid cells they would see.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from hyreach.arm_description import N_JOINTS, ArmDescription
from hyreach.backbone import tip_pose
from hyreach.occupancy import OCCUPIED, UNKNOWN, OccupancyGrid
from hyreach.se3 import Array
from workers.perception.safe_moves import SAFE_MARGIN as SAFE_MARGIN  # re-exported
from workers.perception.safe_moves import SafeMoves


class ExplorationSettings(BaseModel):
    """Distances in metres, angles in radians."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    columns: int = Field(4, ge=1, le=8, description="camera positions across (horizontal)")
    rows: int = Field(3, ge=1, le=6, description="camera positions up/down")
    spacing: float = Field(0.055, gt=0.005, le=0.2, description="between neighbouring views, m")
    fixation: float = Field(0.35, gt=0.05, le=2.0, description="look-at distance ahead, m")
    region: float = Field(0.2, gt=0.01, le=0.5, description="home region radius, m")
    up_columns: int = Field(
        3, ge=0, le=8, description="views across looking above the fixation point (0: none)"
    )
    look_up: float = Field(
        0.3, ge=0.0, le=1.0, description="how far above the fixation point those views look, m"
    )
    nbv_region: float = Field(0.2, gt=0.01, le=0.5, description="NBV candidates within, m")
    min_height: float = Field(0.12, description="lowest camera height, m (world z)")
    mount_z: float = Field(
        0.0, description="height of the surface the arm stands on (its base frame's), m"
    )
    roi_radius: float = Field(
        0.3, gt=0.05, le=1.0, description="NBV looks at and counts cells within this of fixation, m"
    )


def camera_of(u: Array, arm: ArmDescription) -> Array:
    """Model camera poses T_world_cam (B, 4, 4) for actuations (B, 9): the camera sits
    `forward_offset` ahead of the tip, looking along the tip tangent."""
    T = tip_pose(np.atleast_2d(u), arm)
    T[:, :3, 3] += T[:, :3, 2] * arm.camera.forward_offset
    return T


def look_ik(
    u0: Array,
    position: Array,
    look_at: Array,
    arm: ArmDescription,
    iterations: int = 60,
    damping: float = 0.05,
) -> tuple[Array, float]:
    """Joint angles putting the model camera at `position` (3,) m looking at `look_at` (3,) m,
    starting from actuations `u0` (9,), the pressures kept: `look_ik_batch` for one problem.
    Returns the actuations (9,) and the residual (m, with 1 rad of look error counted as
    0.1 m)."""
    u, res = look_ik_batch(
        np.asarray(u0, dtype=float)[None],
        np.asarray(position, dtype=float)[None],
        np.asarray(look_at, dtype=float)[None],
        arm,
        iterations,
        damping,
    )
    return u[0], float(res[0])


def look_ik_batch(
    u0: Array,
    positions: Array,
    looks: Array,
    arm: ArmDescription,
    iterations: int = 60,
    damping: float = 0.05,
) -> tuple[Array, Array]:
    """`look_ik` for B problems at once: actuations (B, 9) from starts `u0` (B, 9) putting the
    model camera at `positions` (B, 3) m looking at `looks` (B, 3) m, and their residuals (B,).
    Damped least squares on the six joints with a finite-difference Jacobian, each step
    clipped to 0.2 rad and the joints to their limits; a problem stops once its residual is
    below 1e-4 (each problem's iterates are those it would have alone)."""
    u = np.array(u0, dtype=float, copy=True)
    positions, looks = np.asarray(positions, float), np.asarray(looks, float)
    b = len(u)
    lo, hi = arm.actuation_lower[:N_JOINTS], arm.actuation_upper[:N_JOINTS]
    eps = 1e-5
    offsets = np.vstack([np.zeros(N_JOINTS), np.eye(N_JOINTS) * eps])  # (7, 6)
    reg = damping**2 * np.eye(2 * 3)

    def residual(uu: Array, p: Array, look: Array) -> Array:
        T = camera_of(uu, arm)
        c, z = T[:, :3, 3], T[:, :3, 2]
        d = look - c
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return np.concatenate([p - c, 0.1 * (d - z)], axis=1)

    err = residual(u, positions, looks)
    active = np.arange(b)
    for _ in range(iterations):
        if not len(active):
            break
        probe = np.repeat(u[active, None], N_JOINTS + 1, axis=1)  # (A, 7, 9)
        probe[:, :, :N_JOINTS] += offsets
        r = residual(
            probe.reshape(-1, 9),
            np.repeat(positions[active], N_JOINTS + 1, axis=0),
            np.repeat(looks[active], N_JOINTS + 1, axis=0),
        ).reshape(len(active), N_JOINTS + 1, 6)
        err[active] = r[:, 0]
        moving = np.linalg.norm(r[:, 0], axis=1) >= 1e-4
        active, r = active[moving], r[moving]
        if not len(active):
            break
        J = -np.swapaxes(r[:, 1:] - r[:, :1], 1, 2) / eps  # (A, 6 residuals, 6 joints)
        e = r[:, 0]
        lam = np.linalg.solve(J @ np.swapaxes(J, 1, 2) + reg, e[..., None])  # (A, 6, 1)
        step = (np.swapaxes(J, 1, 2) @ lam)[..., 0]
        u[active, :N_JOINTS] = np.clip(u[active, :N_JOINTS] + np.clip(step, -0.2, 0.2), lo, hi)
    return u, np.linalg.norm(err, axis=1)


def initial_viewpoints(
    home: Array, arm: ArmDescription, settings: ExplorationSettings | None = None
) -> Array:
    """Actuations (M, 9) of the initial views: a rows x columns grid of camera positions around
    the home camera, across its view direction, all looking at the fixation point, home first;
    then a row of `up_columns` across the home camera looking `look_up` m above it, so what rises
    above the first views' upper image edge (a board, a branch) is seen before anything moves
    there. The arm visits them in order and returns home: each view, the move to it from the
    one before and the last view's move home keep the arm clear of the surface it stands on
    (`SafeMoves`, no obstacle known yet; the home region is kept clear by the operator), and a
    view no IK solution reaches so is left out."""
    s = settings or ExplorationSettings()
    home = np.asarray(home, dtype=float)
    T0 = camera_of(home, arm)[0]
    c0, z0 = T0[:3, 3], T0[:3, 2]
    fix = c0 + z0 * s.fixation
    across = np.cross(z0, [0.0, 0.0, 1.0])
    across /= np.linalg.norm(across) or 1.0
    up = np.cross(across, z0)
    xs = (np.arange(s.columns) - (s.columns - 1) / 2) * s.spacing
    ys = (np.arange(s.rows) - (s.rows - 1) / 2) * s.spacing
    offsets = [(x, y) for y in ys for x in xs]
    offsets.sort(key=lambda o: o[0] ** 2 + o[1] ** 2)
    targets = [(c0 + across * x + up * y, fix) for x, y in offsets if np.hypot(x, y) >= 1e-6]
    above = fix + np.array([0.0, 0.0, s.look_up])
    targets += [
        (c0 + across * x, above)
        for x in (np.arange(s.up_columns) - (s.up_columns - 1) / 2) * s.spacing
    ]
    safe = SafeMoves(None, arm, s.mount_z)
    out = [home]
    for position, look in targets:
        u = safe_look(out[-1], home, position, look, arm, s, safe)
        if u is not None:
            out.append(u)
    while len(out) > 1 and not safe.move(out[-1], home):
        out.pop()  # (safe.move(u, home) is checked for the last one; this is a backstop)
    return np.array(out)


IK_SEEDS = 6  # perturbed home configurations tried when the nearer seeds give no safe view
IK_SEED_SPREAD = 0.5  # rad: their spread per joint


def safe_look(
    here: Array,
    home: Array,
    position: Array,
    look_at: Array,
    arm: ArmDescription,
    s: ExplorationSettings,
    safe: SafeMoves,
) -> Array | None:
    """Actuations (9,) putting the camera at `position` (3,) m looking at `look_at` (3,) m, in
    the home region, clear (`safe.pose`), reached clear from `here` (9,) and clear on the way
    back to `home` (9,): IK from `here`; failing that, the solution with the least joint travel
    from `here` of IK from `home` and from `IK_SEEDS` perturbations of it (deterministic); None
    when none is."""
    here, home = np.asarray(here, dtype=float), np.asarray(home, dtype=float)

    def ok(u: Array, res: float) -> bool:
        return (
            res < 0.01
            and _in_region(u, home, arm, s)
            and safe.pose(u)
            and safe.move(here, u)
            and safe.move(u, home)
        )

    u, res = look_ik(here, position, look_at, arm)
    if ok(u, res):
        return u
    rng = np.random.default_rng(0)
    found = []
    for k in range(1 + IK_SEEDS):
        seed = home.copy()
        if k:
            seed[:N_JOINTS] += rng.normal(0.0, IK_SEED_SPREAD, N_JOINTS)
        u, res = look_ik(seed, position, look_at, arm)
        if ok(u, res):
            found.append((float(np.max(np.abs(u - here)[:N_JOINTS])), k, u))
    return min(found, key=lambda f: f[:2])[2] if found else None


def _in_region(u: Array, home: Array, arm: ArmDescription, s: ExplorationSettings) -> bool:
    c = camera_of(u, arm)[0, :3, 3]
    c0 = camera_of(home, arm)[0, :3, 3]
    inside = bool(np.linalg.norm(c - c0) <= s.region and c[2] >= s.min_height)
    return inside and bool(np.all(u >= arm.actuation_lower) and np.all(u <= arm.actuation_upper))


def visible_unknown(
    grid: OccupancyGrid,
    T_world_cam: Array,
    K: Array,
    image_size: tuple[int, int],
    max_depth: float = 1.0,
    rays: tuple[int, int] = (24, 18),
    roi: tuple[Array, float] | None = None,
    weight: NDArray[np.float32] | None = None,
) -> float:
    """How many distinct unknown voxels a camera at `T_world_cam` (4, 4) would see: rays through
    a `rays` (cols, rows) pixel lattice, marched at half-voxel steps until they meet an occupied
    voxel or `max_depth` m. Voxels outside the grid, or outside the ball `roi` (centre (3,) m,
    radius m) when given, do not count; with `weight` (the grid's voxels, raveled) each voxel
    counts its weight."""
    w, h = image_size
    us = (np.arange(rays[0]) + 0.5) * w / rays[0]
    vs = (np.arange(rays[1]) + 0.5) * h / rays[1]
    uu, vv = np.meshgrid(us, vs)
    pix = np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)])
    d = (T_world_cam[:3, :3] @ (np.linalg.inv(K) @ pix)).T
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    steps = np.arange(grid.voxel, max_depth, grid.voxel / 2)
    pts = T_world_cam[:3, 3] + d[:, None, :] * steps[None, :, None]  # (R, S, 3)
    idx = np.floor((pts - grid.origin) / grid.voxel).astype(np.int64)
    shape = np.array(grid.states.shape)
    inside = np.all((idx >= 0) & (idx < shape), axis=-1)
    flat = np.where(inside, np.ravel_multi_index(tuple(np.clip(idx, 0, shape - 1).T), shape).T, -1)
    state = np.where(inside, grid.states.ravel()[np.maximum(flat, 0)], UNKNOWN)
    blocked = np.cumsum(state == OCCUPIED, axis=1) > 0
    seen = inside & ~blocked & (state == UNKNOWN)
    if roi is not None:
        seen &= np.linalg.norm(pts - roi[0], axis=-1) <= roi[1]
    cells = np.unique(flat[seen])
    return float(cells.size) if weight is None else float(weight[cells].sum())


UNSEEN_WEIGHT = 0.25  # what an unknown voxel no view has covered counts, against an occluded one


def line_clear(grid: OccupancyGrid, a: Array, b: Array) -> bool:
    """Whether the segment a -> b (3,) m passes no occupied voxel (sampled every half voxel;
    unknown voxels do not block: a view along it would see into them)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / (grid.voxel / 2))) + 1)
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    idx, inside = grid.index(pts)
    idx = idx[inside]
    return not bool((grid.states[idx[:, 0], idx[:, 1], idx[:, 2]] == OCCUPIED).any())


def occlusion_weight(
    grid: OccupancyGrid,
    cams: Array,
    K: Array,
    size: tuple[int, int],
    roi: tuple[Array, float],
    max_depth: float = 1.0,
) -> NDArray[np.float32]:
    """Per voxel (raveled), what seeing it is worth when looking for a goal none of the views
    `cams` (V, 4, 4) camera-to-world found: 1 for an unknown voxel inside some view's field of
    view within `max_depth` m (occluded: behind what that view saw, where a hidden object is),
    `UNSEEN_WEIGHT` for one no view covered (mostly the space above the views), 0 elsewhere.
    Only voxels within the ball `roi` (centre (3,) m, radius m) are looked at."""
    weight = np.zeros(grid.states.size, dtype=np.float32)
    lo = np.clip(grid.index(roi[0] - roi[1])[0], 0, np.asarray(grid.shape) - 1)
    hi = np.clip(grid.index(roi[0] + roi[1])[0] + 1, 0, np.asarray(grid.shape))
    axes = [np.arange(a, b) for a, b in zip(lo, hi, strict=True)]
    idx = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    idx = idx[grid.states[idx[:, 0], idx[:, 1], idx[:, 2]] == UNKNOWN]
    centres = grid.centers(idx)
    near = np.linalg.norm(centres - roi[0], axis=1) <= roi[1]
    idx, centres = idx[near], centres[near]
    covered = np.zeros(len(idx), dtype=bool)
    w, h = size
    for T in cams:
        pc = (centres - T[:3, 3]) @ T[:3, :3]  # camera frame
        z = pc[:, 2]
        ok = (z > 0.01) & (z <= max_depth)
        u = K[0, 0] * pc[:, 0] / np.where(ok, z, 1.0) + K[0, 2]
        v = K[1, 1] * pc[:, 1] / np.where(ok, z, 1.0) + K[1, 2]
        covered |= ok & (u >= 0) & (u < w) & (v >= 0) & (v < h)
    flat = np.ravel_multi_index(tuple(idx.T), grid.shape)
    weight[flat] = np.where(covered, 1.0, UNSEEN_WEIGHT)
    return weight


def next_best_views(
    grid: OccupancyGrid,
    home: Array,
    visited: Array,
    arm: ArmDescription,
    count: int = 4,
    target_hint: Array | None = None,
    settings: ExplorationSettings | None = None,
    candidates: int = 64,
    seed: int = 0,
    start: Array | None = None,
) -> tuple[Array, list[float]]:
    """Up to `count` further viewpoints (M, 9) and their scores, greedily: candidate cameras in
    the ball of `nbv_region` m around the home camera, each looking at `target_hint` or at a
    frontier voxel (unknown, next to free space) ahead of the arm, scored by `visible_unknown`
    (times 0.2 + `target_sight` with a hint: a view that sees the target past what occludes it
    counts six times one that does not; without one, `occlusion_weight`: occluded unknown space,
    where a hidden goal is, counts four times space no view has covered, and half the candidates
    look at an occluded voxel they have a clear line to); a chosen view's cells count as seen
    for the next.
    Every view, the straight move to it from the one before (from `start` (9,), the arm's
    configuration now, default `home`) and the move from it back to `home`, keep the whole arm
    `SAFE_MARGIN` m clear of every occupied voxel and of the surface the arm stands on:
    exploring never touches what has been seen. (Unknown space counts as clear here, as the
    home region does: views exist to see it, and the initial views look above the scene too,
    so what rises into the arm's way has been seen.)"""
    s = settings or ExplorationSettings()
    home = np.asarray(home, dtype=float)
    rng = np.random.default_rng(seed)
    T0 = camera_of(home, arm)[0]
    c0 = T0[:3, 3]
    fixation = c0 + T0[:3, 2] * s.fixation
    roi = (fixation if target_hint is None else np.asarray(target_hint, float), s.roi_radius)
    if target_hint is not None:
        looks = np.asarray(target_hint, float)[None]
    else:
        looks = _frontier(grid, roi[0], roi[1])
        if len(looks) == 0:
            looks = fixation[None]
    seen_cams = camera_of(visited, arm)[:, :3, 3] if len(visited) else np.zeros((0, 3))
    K = arm.camera.K
    size = (arm.camera.width, arm.camera.height)
    safe = SafeMoves(grid, arm, s.mount_z)
    # looking for a goal no view found: occluded space counts more than space no view covered,
    # and half the candidates look at an occluded voxel they have a clear line to (through a
    # gap: a hole in a board, between leaves)
    weight = (
        occlusion_weight(grid, camera_of(visited, arm), K, size, roi)
        if target_hint is None and len(visited)
        else None
    )
    occluded = (
        np.zeros((0, 3))
        if weight is None
        else grid.centers(np.stack(np.unravel_index(np.flatnonzero(weight == 1.0), grid.shape), 1))
    )
    pool: list[tuple[Array, Array, Array]] = []
    attempts = iter(range(candidates * 8))
    while len(pool) < candidates:
        # the next `candidates` attempts' draws (in the order one at a time would make them),
        # their IK solved as one batch, kept in order until the pool is full
        drawn: list[tuple[Array, Array]] = []
        for attempt in itertools.islice(attempts, candidates):
            p = c0 + rng.uniform(-1, 1, 3) * s.nbv_region
            if np.linalg.norm(p - c0) > s.nbv_region or p[2] < s.min_height:
                continue
            if len(seen_cams) and np.min(np.linalg.norm(seen_cams - p, axis=1)) < 0.03:
                continue
            if len(occluded) and attempt % 2 == 0:
                look = occluded[rng.integers(len(occluded))]
                if not line_clear(grid, p, look):
                    continue
            else:
                look = looks[rng.integers(len(looks))]
            drawn.append((p, look))
        if not drawn:
            break
        at, towards = (np.array(x) for x in zip(*drawn, strict=True))
        sols, res = look_ik_batch(np.repeat(home[None], len(at), axis=0), at, towards, arm)
        within = np.all((sols >= arm.actuation_lower) & (sols <= arm.actuation_upper), axis=1)
        for u, r, ok, look in zip(sols, res, within, towards, strict=True):
            if len(pool) < candidates and r <= 0.01 and ok and safe.pose(u):
                pool.append((u, camera_of(u, arm)[0], look))
    work = OccupancyGrid(grid.states.copy(), grid.origin, grid.voxel)
    chosen: list[Array] = []
    gains: list[float] = []
    sight = (
        np.ones(len(pool))
        if target_hint is None
        else np.array([0.2 + target_sight(grid, T[:3, 3], target_hint) for _, T, _ in pool])
    )
    here = home if start is None else np.asarray(start, dtype=float)
    while len(chosen) < count and pool:
        scores = [
            (1 + visible_unknown(work, T, K, size, roi=roi, weight=weight)) * w
            for (_, T, _), w in zip(pool, sight, strict=True)
        ]
        # the best-scoring view whose moves (from here, back home) are clear: the moves are
        # checked best first, so most are never checked (the same choice as checking all;
        # ties go to the earlier candidate)
        order = sorted(range(len(pool)), key=lambda i: -scores[i])
        best = next(
            (i for i in order if safe.move(here, pool[i][0]) and safe.move(pool[i][0], home)),
            None,
        )
        if best is None:
            break
        u, T, look = pool.pop(best)
        chosen.append(u)
        gains.append(float(scores[best]))
        here = u
        _mark_seen(work, T, K, size)
        for partner in _stereo_partners(u, T, look, home, arm, s):
            if (
                len(chosen) < count
                and safe.pose(partner)
                and safe.move(here, partner)
                and safe.move(partner, home)
            ):
                chosen.append(partner)  # stereo partners: what the new view sees gets depth
                gains.append(0.0)
                here = partner
        sight = np.delete(sight, best)
        keep = [
            i for i, (_, Tv, _) in enumerate(pool) if np.linalg.norm(Tv[:3, 3] - T[:3, 3]) >= 0.04
        ]
        pool, sight = [pool[i] for i in keep], sight[keep]
    return (np.array(chosen) if chosen else np.zeros((0, 9))), gains


def target_sight(grid: OccupancyGrid, camera: Array, target: Array, radius: float = 0.03) -> float:
    """The share [0, 1] of sight lines from `camera` (3,) m to nine points of a ball of
    `radius` m at `target` (3,) m (its centre and eight points on a smaller sphere) that meet
    no occupied voxel before the ball (unknown voxels do not block: they may be free)."""
    offsets = np.vstack([np.zeros(3), 0.6 * radius * _CUBE_DIRS])
    ends = np.asarray(target, float) + offsets
    d = ends - np.asarray(camera, float)
    length = np.linalg.norm(d, axis=1)
    t = np.arange(grid.voxel, 1.0, grid.voxel / 2)[None, :]
    reach = (length - radius)[:, None]
    pts = camera + (d / length[:, None])[:, None, :] * np.minimum(t, reach)[..., None]
    hit = (grid.lookup(pts) == OCCUPIED) & (t < reach)
    return float((~hit.any(axis=1)).mean())


_CUBE_DIRS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) / np.sqrt(3)


def _stereo_partners(
    u: Array, T: Array, look: Array, home: Array, arm: ArmDescription, s: ExplorationSettings
) -> list[Array]:
    """Viewpoints `spacing` m either side of camera T (across its view), looking at the same
    point, inside the home region: with T they make two stereo pairs, so a point the new view
    sees can be confirmed by two others."""
    across = np.cross(T[:3, 2], [0.0, 0.0, 1.0])
    across /= np.linalg.norm(across) or 1.0
    out = []
    for side in (1.0, -1.0):
        v, res = look_ik(u, T[:3, 3] + side * s.spacing * across, look, arm)
        if res < 0.01 and _in_region(v, home, arm, s):
            out.append(v)
    return out


def _mark_seen(
    grid: OccupancyGrid, T_world_cam: Array, K: Array, size: tuple[int, int], max_depth: float = 1.0
) -> None:
    """Pretend a chosen view saw its unknown cells (FREE), so the next choice looks elsewhere."""
    w, h = size
    uu, vv = np.meshgrid((np.arange(24) + 0.5) * w / 24, (np.arange(18) + 0.5) * h / 18)
    pix = np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)])
    d = (T_world_cam[:3, :3] @ (np.linalg.inv(K) @ pix)).T
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    steps = np.arange(grid.voxel, max_depth, grid.voxel / 2)
    pts = T_world_cam[:3, 3] + d[:, None, :] * steps[None, :, None]
    idx = np.floor((pts - grid.origin) / grid.voxel).astype(np.int64)
    shape = np.array(grid.states.shape)
    inside = np.all((idx >= 0) & (idx < shape), axis=-1)
    cl = np.clip(idx, 0, shape - 1)
    state = np.where(inside, grid.states[cl[..., 0], cl[..., 1], cl[..., 2]], UNKNOWN)
    blocked = np.cumsum(state == OCCUPIED, axis=1) > 0
    sel = inside & ~blocked & (state == UNKNOWN)
    grid.states[cl[sel][:, 0], cl[sel][:, 1], cl[sel][:, 2]] = 1


def _frontier(grid: OccupancyGrid, centre: Array, radius: float, n: int = 64) -> Array:
    """Up to n frontier voxel centres (unknown with a free 6-neighbour) within `radius` m of
    `centre` (3,) m, world m."""
    st = grid.states
    free = st == 1
    near_free = np.zeros_like(free)
    for ax in range(3):
        near_free |= np.roll(free, 1, axis=ax) | np.roll(free, -1, axis=ax)
    idx = np.argwhere((st == UNKNOWN) & near_free)
    if len(idx) == 0:
        return np.zeros((0, 3))
    pts = grid.origin + (idx + 0.5) * grid.voxel
    pts = pts[np.linalg.norm(pts - centre, axis=1) <= radius]
    if len(pts) > n:
        pts = pts[np.random.default_rng(0).choice(len(pts), n, replace=False)]
    return pts

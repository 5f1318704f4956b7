"""Triangle meshes with texture coordinates for the scene primitives, written as OBJ files.

PyBullet's built-in primitive visuals stretch one texture over a whole face, so a 1.4 m table
would show a single blurry image; these meshes tile the texture every `texture_scale` metres,
so surfaces keep a realistic texel density in the tip camera. Vertices are in the primitive's
local frame (metres); cylinders and capsules run along z.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from hyreach.scene.schema import Box, Capsule, Cylinder, Primitive, Sphere

Mesh = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # vertices, normals, uvs, faces


def box_mesh(size: tuple[float, float, float], scale: float) -> Mesh:
    """Box of full extents `size`: 6 faces of 2 triangles, UVs in metres / `scale`."""
    hx, hy, hz = (s / 2 for s in size)
    verts: list[np.ndarray] = []
    norms: list[np.ndarray] = []
    uvs: list[list[float]] = []
    faces: list[list[int]] = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u_ax, v_ax = [a for a in range(3) if a != axis]
            half = np.array([hx, hy, hz])
            corners = []
            for cu, cv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = np.zeros(3)
                p[axis] = sign * half[axis]
                p[u_ax] = cu * half[u_ax]
                p[v_ax] = cv * half[v_ax]
                corners.append(p)
            base = len(verts)
            n = np.zeros(3)
            n[axis] = sign
            for p in corners:
                verts.append(p)
                norms.append(n)
                uvs.append([(p[u_ax] + half[u_ax]) / scale, (p[v_ax] + half[v_ax]) / scale])
            tri = [(0, 1, 2), (0, 2, 3)]
            if np.dot(np.cross(corners[1] - corners[0], corners[2] - corners[0]), n) < 0:
                tri = [(0, 2, 1), (0, 3, 2)]  # keep triangles counter-clockwise seen from outside
            faces += [[base + a, base + b, base + c] for a, b, c in tri]
    return np.array(verts), np.array(norms), np.array(uvs), np.array(faces)


def _revolve(profile: list[tuple[float, float, float]], scale: float, segments: int = 32) -> Mesh:
    """Surface of revolution about z from a profile of (radius, z, arc_length) samples."""
    verts, norms, uvs, faces = [], [], [], []
    prof = np.array(profile)
    for i, (r, z, s) in enumerate(prof):
        # normal of the profile curve, rotated about z
        j0, j1 = max(i - 1, 0), min(i + 1, len(prof) - 1)
        dr, dz = prof[j1, 0] - prof[j0, 0], prof[j1, 1] - prof[j0, 1]
        nr, nz = dz, -dr
        nn = np.hypot(nr, nz) or 1.0
        for k in range(segments + 1):
            a = 2 * np.pi * k / segments
            c, sn = np.cos(a), np.sin(a)
            verts.append([r * c, r * sn, z])
            norms.append([nr / nn * c, nr / nn * sn, nz / nn])
            circumference = 2 * np.pi * max(prof[:, 0].max(), 1e-6)
            uvs.append([k / segments * circumference / scale, s / scale])
    row = segments + 1
    for i in range(len(prof) - 1):
        for k in range(segments):
            a, b = i * row + k, i * row + k + 1
            c, d = (i + 1) * row + k, (i + 1) * row + k + 1
            faces += [[a, b, d], [a, d, c]]
    return np.array(verts), np.array(norms), np.array(uvs), np.array(faces)


def _profile_cylinder(
    radius: float, length: float, cap_r: float = 0.0
) -> list[tuple[float, float, float]]:
    h = length / 2
    pts: list[tuple[float, float, float]] = []
    s = 0.0
    if cap_r > 0:  # hemispherical caps (capsule)
        for t in np.linspace(-np.pi / 2, 0, 8):
            pts.append((radius * np.cos(t), -h + radius * np.sin(t), s))
            s += radius * np.pi / 2 / 7
    else:  # flat caps
        pts += [(0.0, -h, 0.0), (radius, -h, radius)]
        s = radius
    pts.append((radius, h, s + length))
    s += length
    if cap_r > 0:
        for t in np.linspace(0, np.pi / 2, 8)[1:]:
            s += radius * np.pi / 2 / 7
            pts.append((radius * np.cos(t), h + radius * np.sin(t), s))
    else:
        pts.append((0.0, h, s + radius))
    # duplicate the rim vertices for sharp edges on flat caps
    return pts


def primitive_mesh(prim: Primitive, scale: float) -> Mesh:
    """Mesh for a scene primitive, in its local frame."""
    if isinstance(prim, Box):
        return box_mesh(prim.size, scale)
    if isinstance(prim, Cylinder):
        h = prim.length / 2
        r = prim.radius
        prof = [
            (0.0, -h, 0.0),
            (r, -h, r),
            (r, -h, r),
            (r, h, r + prim.length),
            (r, h, r + prim.length),
            (0.0, h, 2 * r + prim.length),
        ]
        return _revolve(prof, scale)
    if isinstance(prim, Sphere):
        r = prim.radius
        ts = np.linspace(-np.pi / 2, np.pi / 2, 17)
        return _revolve([(r * np.cos(t), r * np.sin(t), r * (t + np.pi / 2)) for t in ts], scale)
    if isinstance(prim, Capsule):
        return _revolve(_profile_cylinder(prim.radius, prim.length, prim.radius), scale)
    raise TypeError(f"unknown primitive {type(prim).__name__}")


def obj_text(mesh: Mesh) -> str:
    """Wavefront OBJ text for a mesh (1-based indices, v/vt/vn)."""
    v, n, uv, f = mesh
    lines = [f"v {a:.6f} {b:.6f} {c:.6f}" for a, b, c in v]
    lines += [f"vt {a:.6f} {b:.6f}" for a, b in uv]
    lines += [f"vn {a:.6f} {b:.6f} {c:.6f}" for a, b, c in n]
    lines += [
        f"f {a + 1}/{a + 1}/{a + 1} {b + 1}/{b + 1}/{b + 1} {c + 1}/{c + 1}/{c + 1}"
        for a, b, c in f
    ]
    return "\n".join(lines) + "\n"


def mesh_file(prim: Primitive, scale: float, cache_dir: Path) -> Path:
    """Write (once) the primitive's OBJ into `cache_dir`, named by a hash of its content."""
    text = obj_text(primitive_mesh(prim, scale))
    digest = hashlib.sha1(text.encode()).hexdigest()[:16]
    path = cache_dir / f"mesh_{digest}.obj"
    if not path.exists():
        cache_dir.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return path

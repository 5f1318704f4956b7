"""Procedural, tileable texture images for scene materials (numpy + OpenCV only).

Every `TextureKind` has a generator that returns a luminance-like pattern around 1.0 (and, for
kinds with their own structure such as leaf veins, a per-channel pattern); `texture_image` tints
it by `Material.color`. All images are deterministic in (kind, colour, size, seed), tile
seamlessly (noise is built in the Fourier domain, patterns use whole periods) and carry real
high-frequency detail, because multi-view stereo matches on it. Image axes: rows are v, columns
u; the renderer repeats one image every `Material.texture_scale` metres.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from hyreach.scene.schema import Material, TextureKind

Image = NDArray[np.uint8]
Pattern = NDArray[np.float64]

_KIND_SALT: dict[str, int] = {
    "plain": 11,
    "wood": 23,
    "wall": 37,
    "leaf": 41,
    "fruit": 53,
    "metal": 67,
    "bark": 79,
    "fabric": 83,
    "checker": 97,
}


def _noise(
    rng: np.random.Generator, n: int, sigma_u: float, sigma_v: float | None = None
) -> Pattern:
    """Periodic Gaussian-filtered white noise (n, n), zero mean, unit std. `sigma_u`/`sigma_v`
    are the blur widths in pixels along columns/rows (anisotropic when they differ)."""
    sigma_v = sigma_u if sigma_v is None else sigma_v
    white = rng.standard_normal((n, n))
    f = np.fft.fftfreq(n)
    fv, fu = np.meshgrid(f, f, indexing="ij")
    gain = np.exp(-2.0 * np.pi**2 * ((fu * sigma_u) ** 2 + (fv * sigma_v) ** 2))
    out = np.real(np.fft.ifft2(np.fft.fft2(white) * gain))
    out -= out.mean()
    return out / (out.std() + 1e-12)


def _fbm(rng: np.random.Generator, n: int, base_sigma: float, octaves: int = 4) -> Pattern:
    """Fractal noise: octaves of periodic noise, each half the blur and half the amplitude."""
    total = np.zeros((n, n))
    amp, sigma = 1.0, base_sigma
    for _ in range(octaves):
        total += amp * _noise(rng, n, max(sigma, 0.5))
        amp *= 0.5
        sigma *= 0.5
    return total / (total.std() + 1e-12)


def _grid(n: int) -> tuple[Pattern, Pattern]:
    """Normalised coordinates (v, u) in [0, 1), each (n, n)."""
    t = np.arange(n) / n
    return np.meshgrid(t, t, indexing="ij")


def _grain(rng: np.random.Generator, n: int, amount: float) -> Pattern:
    """Pixel-scale noise that keeps the Laplacian energy stereo needs."""
    return amount * _noise(rng, n, 0.6)


def _plain(rng: np.random.Generator, n: int) -> Pattern:
    return 1.0 + 0.05 * _fbm(rng, n, n / 10) + _grain(rng, n, 0.06)


def _wall(rng: np.random.Generator, n: int) -> Pattern:
    roller = 0.025 * _noise(rng, n, n / 40, n / 4)  # vertical roller strokes
    blotch = 0.03 * _fbm(rng, n, n / 6)
    dots = np.zeros((n, n))
    k = n * n // 90
    vs, us = rng.integers(0, n, k), rng.integers(0, n, k)
    dots[vs, us] = rng.uniform(-0.25, 0.15, k)
    speckle = cv2.GaussianBlur(dots, (3, 3), 0.6) * 2.0
    return 1.0 + roller + blotch + speckle + _grain(rng, n, 0.05)


def _wood(rng: np.random.Generator, n: int) -> Pattern:
    v, u = _grid(n)
    warp = _noise(rng, n, n / 8)
    rings = int(rng.integers(5, 9))
    phase = rings * v + 0.35 * warp + 0.15 * np.sin(2 * np.pi * u)
    bands = 0.5 + 0.5 * np.sin(2 * np.pi * phase) ** 3
    fibres = _noise(rng, n, n / 6, 0.7)  # long streaks along u
    return 0.8 + 0.3 * bands + 0.07 * fibres + _grain(rng, n, 0.04)


def _metal(rng: np.random.Generator, n: int) -> Pattern:
    brushed = _noise(rng, n, n / 3, 0.6)
    sheen = 0.05 * _noise(rng, n, n / 5)
    return 1.0 + 0.09 * brushed + sheen + _grain(rng, n, 0.03)


def _bark(rng: np.random.Generator, n: int) -> Pattern:
    ridges = _noise(rng, n, 1.5, n / 12)  # along v
    cracks = np.clip(-(ridges + 0.3 * _noise(rng, n, 2.0)) - 0.9, 0.0, None)
    rough = _fbm(rng, n, 6.0)
    return 0.95 + 0.12 * ridges - 0.35 * cracks + 0.08 * rough + _grain(rng, n, 0.05)


def _fabric(rng: np.random.Generator, n: int) -> Pattern:
    v, u = _grid(n)
    threads = max(16, n // 8)
    su, sv = np.sin(np.pi * threads * u), np.sin(np.pi * threads * v)
    cell_u = np.floor(threads * u).astype(int)
    cell_v = np.floor(threads * v).astype(int)
    over = (cell_u + cell_v) % 2 == 0  # plain weave: warp over weft on alternate cells
    warp = np.abs(su)
    weft = np.abs(sv)
    weave = np.where(over, warp, weft)
    fibre = _noise(rng, n, 0.8, 2.5)
    return 0.8 + 0.25 * weave + 0.06 * fibre + 0.04 * _fbm(rng, n, n / 8) + _grain(rng, n, 0.03)


def _checker(rng: np.random.Generator, n: int) -> Pattern:
    v, u = _grid(n)
    cells = 8
    board = ((np.floor(cells * u) + np.floor(cells * v)) % 2).astype(float)
    return 0.72 + 0.36 * board + 0.03 * _fbm(rng, n, n / 10) + _grain(rng, n, 0.04)


def _fruit(rng: np.random.Generator, n: int) -> Pattern:
    v, _ = _grid(n)
    gradient = 0.06 * np.cos(2 * np.pi * v)  # periodic, lighter at one pole
    blush = 0.05 * _fbm(rng, n, n / 6)
    dots = np.zeros((n, n))
    k = n * n // 140
    vs, us = rng.integers(0, n, k), rng.integers(0, n, k)
    dots[vs, us] = rng.uniform(0.3, 0.7, k)
    lenticels = cv2.GaussianBlur(dots, (5, 5), 0.8) * 3.0
    return 0.95 + gradient + blush + lenticels + _grain(rng, n, 0.04)


def _leaf(rng: np.random.Generator, n: int) -> Pattern:
    """A leaf blade along u: a midrib across the centre row and side veins angled towards the
    tip, lighter than the blade, with a patchy colour variation."""
    veins = np.zeros((n, n), np.float32)
    mid = n // 2
    width = max(2, n // 64)
    cv2.line(veins, (0, mid), (n - 1, mid), 1.0, width, cv2.LINE_AA)
    n_side = int(rng.integers(6, 9))
    spacing = n / n_side
    for i in range(n_side):
        u0 = int((i + rng.uniform(0.2, 0.8)) * spacing)
        reach = int(rng.uniform(0.35, 0.48) * n)
        slant = rng.uniform(0.5, 0.9)
        for side in (-1, 1):
            u1 = int(u0 + slant * reach)
            cv2.line(
                veins, (u0, mid), (u1, mid + side * reach), 0.7, max(1, width // 2), cv2.LINE_AA
            )
    veins = cv2.GaussianBlur(veins, (3, 3), 0.7).astype(np.float64)
    patches = _fbm(rng, n, n / 8)
    return 0.9 + 0.35 * veins + 0.08 * patches + _grain(rng, n, 0.05)


_GENERATORS: dict[str, Callable[[np.random.Generator, int], Pattern]] = {
    "plain": _plain,
    "wood": _wood,
    "wall": _wall,
    "leaf": _leaf,
    "fruit": _fruit,
    "metal": _metal,
    "bark": _bark,
    "fabric": _fabric,
    "checker": _checker,
}


def _tint(pattern: Pattern, color: tuple[float, float, float]) -> Image:
    """Multiply the pattern by the colour, plus a small additive part so that dark colours keep
    their texture; 0..1 floats -> uint8 RGB."""
    rgb = np.asarray(color, dtype=float)
    out = pattern[..., None] * rgb[None, None, :] + 0.12 * (pattern[..., None] - 1.0)
    return np.clip(np.rint(out * 255.0), 0, 255).astype(np.uint8)


@lru_cache(maxsize=64)
def _cached(kind: TextureKind, color: tuple[float, float, float], size: int, seed: int) -> Image:
    rng = np.random.default_rng([seed, _KIND_SALT[kind]])
    image = _tint(_GENERATORS[kind](rng, size), color)
    image.flags.writeable = False
    return image


def texture_image(material: Material, size: int = 256, seed: int = 0) -> Image:
    """The texture of `material` as a (size, size, 3) uint8 RGB image, deterministic in the
    material's kind and colour, `size` (px, 16..4096) and `seed`; tiles seamlessly."""
    if not 16 <= size <= 4096:
        raise ValueError(f"texture size must be 16..4096 px, got {size}")
    color = (float(material.color[0]), float(material.color[1]), float(material.color[2]))
    return _cached(material.texture, color, int(size), int(seed)).copy()


def texture_file(material: Material, cache_dir: Path, seed: int = 0, size: int = 256) -> Path:
    """Write `material`'s texture as a PNG under `cache_dir` (created if needed) once, named by
    the hash of its pixels, and return the path; an existing file is reused."""
    image = texture_image(material, size, seed)
    digest = hashlib.sha256(image.tobytes() + f"{size}".encode()).hexdigest()[:20]
    cache_dir = Path(cache_dir)
    path = cache_dir / f"tex_{material.texture}_{digest}.png"
    if path.is_file():
        return path
    cache_dir.mkdir(parents=True, exist_ok=True)
    ok, encoded = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    if not ok:
        raise OSError(f"could not encode texture {path.name}")
    fd, tmp = tempfile.mkstemp(dir=cache_dir, suffix=".png.tmp")
    with os.fdopen(fd, "wb") as f:
        f.write(encoded.tobytes())
    os.replace(tmp, path)  # atomic: concurrent writers produce the same bytes
    return path

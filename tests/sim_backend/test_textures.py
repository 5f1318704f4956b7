"""Procedural textures: shape, determinism, distinct kinds, real high-frequency detail."""

from __future__ import annotations

import itertools
import typing

import cv2
import numpy as np
import pytest

from hyreach.scene.schema import Material, TextureKind
from sim_backend.textures import texture_file, texture_image

KINDS: tuple[str, ...] = typing.get_args(TextureKind)
MID = (0.55, 0.45, 0.35)


def _laplacian(image: np.ndarray) -> float:
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(np.float64)
    return float(np.abs(cv2.Laplacian(grey, cv2.CV_64F)).mean())


def test_every_kind_has_a_generator() -> None:
    assert set(KINDS) == {
        "plain", "wood", "wall", "leaf", "fruit", "metal", "bark", "fabric", "checker",
    }  # fmt: skip


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("size", [32, 256])
def test_shape_and_dtype(kind: str, size: int) -> None:
    image = texture_image(Material(texture=kind, color=MID), size=size, seed=3)
    assert image.shape == (size, size, 3)
    assert image.dtype == np.uint8


@pytest.mark.parametrize("kind", KINDS)
def test_deterministic_in_seed(kind: str) -> None:
    m = Material(texture=kind, color=MID)
    a, b = texture_image(m, 128, seed=5), texture_image(m, 128, seed=5)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, texture_image(m, 128, seed=6))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("color", [MID, (0.05, 0.05, 0.05), (0.95, 0.95, 0.95), (0.8, 0.1, 0.1)])
def test_high_frequency_detail(kind: str, color: tuple[float, float, float]) -> None:
    """Stereo needs texture at pixel scale, even on near-black or near-white materials."""
    image = texture_image(Material(texture=kind, color=color), 256)
    assert _laplacian(image) > 3.0
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(float)
    assert grey.std() > 2.0


def test_kinds_differ() -> None:
    images = {k: texture_image(Material(texture=k, color=MID), 128).astype(float) for k in KINDS}
    for a, b in itertools.combinations(KINDS, 2):
        assert np.abs(images[a] - images[b]).mean() > 2.0, (a, b)


@pytest.mark.parametrize("kind", KINDS)
def test_tinted_by_colour(kind: str) -> None:
    red = texture_image(Material(texture=kind, color=(0.85, 0.1, 0.1)), 64).reshape(-1, 3)
    blue = texture_image(Material(texture=kind, color=(0.1, 0.2, 0.85)), 64).reshape(-1, 3)
    r_mean, b_mean = red.mean(axis=0), blue.mean(axis=0)
    assert r_mean[0] > 2 * r_mean[2]
    assert b_mean[2] > 2 * b_mean[0]
    expected = 255 * np.array([0.85, 0.1, 0.1])
    assert np.all(np.abs(r_mean - expected) < 45)


@pytest.mark.parametrize("kind", [k for k in KINDS if k != "leaf"])
def test_tiles_seamlessly(kind: str) -> None:
    """The step across the wrap-around seam is no bigger than the biggest step between two
    neighbouring rows (columns) inside the image: repeated, the texture shows no seam."""
    image = texture_image(Material(texture=kind, color=MID), 128).astype(float)
    for axis in (0, 1):
        seam = np.abs(np.take(image, 0, axis) - np.take(image, -1, axis)).mean()
        steps = np.abs(np.diff(image, axis=axis)).mean(axis=(1 - axis, 2))
        assert seam <= 1.05 * steps.max() + 1.0, (axis, seam, steps.max())


def test_returned_image_is_a_private_copy() -> None:
    m = Material(texture="wood", color=MID)
    a = texture_image(m, 64)
    a[:] = 0
    assert texture_image(m, 64).any()


def test_bad_size_rejected() -> None:
    with pytest.raises(ValueError, match=r"16\.\.4096"):
        texture_image(Material(), size=8)


def test_texture_file_written_once(tmp_path) -> None:
    m = Material(texture="bark", color=(0.4, 0.3, 0.2))
    path = texture_file(m, tmp_path / "cache", seed=2)
    assert path.is_file() and path.suffix == ".png" and path.parent == tmp_path / "cache"
    stamp = path.stat().st_mtime_ns
    again = texture_file(m, tmp_path / "cache", seed=2)
    assert again == path and again.stat().st_mtime_ns == stamp
    decoded = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    assert np.array_equal(decoded, texture_image(m, 256, seed=2))
    other = texture_file(m, tmp_path / "cache", seed=3)
    assert other != path
    assert (
        texture_file(Material(texture="bark", color=(0.4, 0.3, 0.25)), tmp_path / "cache") != path
    )
    assert not list((tmp_path / "cache").glob("*.tmp"))

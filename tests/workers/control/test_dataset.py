"""The dataset file round-trips with its metadata; collection is resumable and merges."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hyreach.errors import ConfigError
from workers.control.collect import collect_range, merge_chunks
from workers.control.dataset import FIELDS, PoseActDataset, load_dataset, save_dataset
from workers.control.sweep import SweepSpec

from .conftest import toy_dataset


def test_round_trip_keeps_arrays_and_metadata(tmp_path):
    ds = toy_dataset(30)
    ds.contact[3] = True
    ds.meta |= {"seed": 7, "date": "2026-01-01"}
    path = save_dataset(ds, tmp_path / "d.npz")
    back = load_dataset(path)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(back, f), getattr(ds, f))
    assert back.meta["seed"] == 7 and back.meta["n_samples"] == 30 and back.meta["n_usable"] == 29
    assert json.loads(path.with_suffix(".json").read_text())["date"] == "2026-01-01"


def test_missing_dataset_names_the_fix(tmp_path):
    with pytest.raises(ConfigError, match="hyreach collect"):
        load_dataset(tmp_path / "nope.npz")


def test_concat_sorts_and_drops_duplicates():
    a, b = toy_dataset(5), toy_dataset(5)
    b.index = b.index + 3
    merged = PoseActDataset.concat([b, a], {})
    np.testing.assert_array_equal(merged.index, np.arange(8))


def test_collect_is_resumable_and_merges_with_metadata(tmp_path, arm):
    spec = SweepSpec(n_samples=6, seed=1)
    out = tmp_path / "sweep"
    assert collect_range(spec, out, chunk=3, backend=arm) == 6
    assert collect_range(spec, out, chunk=3, backend=arm) == 0  # everything already there
    ds = load_dataset(merge_chunks(out))
    assert len(ds) == 6
    np.testing.assert_allclose(ds.requested, spec.actuations)
    assert ds.T_sensed.shape == (6, 4, 4) and ds.joints.shape == (6, 6)
    meta = ds.meta
    assert meta["sweep"]["seed"] == 1 and meta["n_samples"] == 6 and meta["scene"] == "open"
    assert meta["arm"]["rigid"]["name"] == "ur5e" and "date" in meta
    assert meta["samples_per_min_per_process"] > 0
    with pytest.raises(ConfigError, match="different sweep"):
        collect_range(SweepSpec(n_samples=6, seed=2), out, chunk=3, backend=arm)

"""The per-child threads benchmark (`bench.stack_threads`) measures what it says: a projection
per setting, alone and among others doing the same, in fresh processes."""

from __future__ import annotations

import os

from bench.stack_threads import measure


def test_every_setting_is_measured_alone_and_among_others() -> None:
    res = measure(points=5_000, repeats=3, load=1)
    cores = os.cpu_count() or 1
    assert set(res) == {(t, loaded) for t in {1, cores} for loaded in (False, True)}
    assert all(0.0 < ms < 1000.0 for ms in res.values()), res

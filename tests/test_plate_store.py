"""The on-disk store of background plates (pipeline.render.plate_store): exact round trips, a
size budget that drops the least recently used, and files it cannot use ignored, not fatal."""

from __future__ import annotations

import logging
import os
import time

import numpy as np

from pipeline.render.plate_store import PlateStore


def plate(value: float, h: int = 4, w: int = 6) -> np.ndarray:
    rng = np.random.default_rng(int(value * 10))
    return (rng.random((h, w, 3)) * value).astype(np.float32)


def test_a_plate_comes_back_bit_for_bit(tmp_path):
    store, p = PlateStore(tmp_path), plate(1.0)
    assert store.load("a") is None
    store.save("a", p)
    back = store.load("a")
    assert back.dtype == np.float32 and np.array_equal(back, p)
    assert [f.name for f in tmp_path.iterdir()] == ["a.npy"]  # no temporary file left


def test_over_the_budget_the_least_recently_used_go_first(tmp_path):
    PlateStore(tmp_path).save("a", plate(1.0))
    size = (tmp_path / "a.npy").stat().st_size
    store = PlateStore(tmp_path, budget=int(3.5 * size))  # room for three
    for i, name in enumerate("abc"):
        store.save(name, plate(i + 1.0))
        os.utime(tmp_path / f"{name}.npy", (time.time() - 100 + i, time.time() - 100 + i))
    assert store.load("a") is not None  # reading "a" makes "b" the least recently used
    store.save("d", plate(4.0))
    assert sorted(f.stem for f in tmp_path.glob("*.npy")) == ["a", "c", "d"]


def test_a_file_it_cannot_use_is_ignored_with_a_warning(tmp_path, caplog):
    store = PlateStore(tmp_path)
    (tmp_path / "torn.npy").write_bytes(b"\x93NUMPY not really")
    np.save(tmp_path / "gray.npy", np.zeros((4, 6), np.float32))
    with caplog.at_level(logging.WARNING):
        assert store.load("torn") is None and store.load("gray") is None
    assert "torn.npy" in caplog.text and "gray.npy" in caplog.text


def test_a_killed_writes_leftover_is_removed_once_stale(tmp_path):
    old, fresh = tmp_path / ".partial-a-1.npy", tmp_path / ".partial-b-2.npy"
    for f in (old, fresh):
        f.write_bytes(b"x" * 10)
    os.utime(old, (time.time() - 7200, time.time() - 7200))
    PlateStore(tmp_path).save("c", plate(1.0))
    assert not old.exists() and fresh.exists()  # another process may still be writing the fresh one


def test_a_folder_it_cannot_write_costs_only_the_plate(tmp_path):
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    store = PlateStore(blocked / "plates")
    store.save("a", plate(1.0))  # no exception: the next process renders the plate again
    assert store.load("a") is None


def test_a_claim_is_held_by_one_process_at_a_time_and_released_on_exit(tmp_path):
    store = PlateStore(tmp_path)
    with store.claim("a-0", wait=False) as first:
        with store.claim("a-0", wait=False) as second:  # another open file: as another process
            assert first and not second
        with store.claim("a-1", wait=False) as other_strip:
            assert other_strip
    with store.claim("a-0", wait=False) as again:
        assert again

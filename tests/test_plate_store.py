"""The on-disk store of background plates (pipeline.rendering.plate_store): exact round trips, a
size budget that drops the least recently used, and files it cannot trust removed, not used."""

from __future__ import annotations

import logging
import os
import stat
import threading
import time

import numpy as np
import pytest

from pipeline.rendering.plate_store import MAGIC, PlateStore, checksum, decode, encode


def plate(value: float, h: int = 4, w: int = 6) -> np.ndarray:
    rng = np.random.default_rng(int(value * 10))
    return (rng.random((h, w, 3)) * value).astype(np.float32)


def test_a_plate_comes_back_bit_for_bit_with_its_checksum(tmp_path):
    store, p = PlateStore(tmp_path), plate(1.0)
    assert store.load("a") is None
    store.save("a", p)
    back, sum_ = store.load("a")
    assert back.dtype == np.float32 and np.array_equal(back, p) and sum_ == checksum(p)
    assert [f.name for f in tmp_path.iterdir()] == ["a.plate"]  # no temporary file left


def test_over_the_budget_the_least_recently_used_go_first(tmp_path):
    PlateStore(tmp_path).save("a", plate(1.0))
    size = (tmp_path / "a.plate").stat().st_size
    store = PlateStore(tmp_path, budget=int(3.5 * size))  # room for three
    for i, name in enumerate("abc"):
        store.save(name, plate(i + 1.0))
        os.utime(tmp_path / f"{name}.plate", (time.time() - 100 + i, time.time() - 100 + i))
    assert store.load("a") is not None  # reading "a" makes "b" the least recently used
    store.save("d", plate(4.0))
    assert sorted(f.stem for f in tmp_path.glob("*.plate")) == ["a", "c", "d"]


def poisoned(good: bytes, how: str) -> bytes:
    """``good`` (a strip's file) damaged as a user or a disk might."""
    head, _, body = good.partition(b"\n")
    n = len(body)
    if how == "nan":  # a right-shaped array of NaN, saved with the right header and checksum
        pixels = np.full((4, 6, 3), np.nan, np.float32)
        return encode(pixels)
    if how == "ones-no-checksum":  # all 1.0 written as a plain .npy under the plate's name
        import io

        buf = io.BytesIO()
        np.save(buf, np.ones((4, 6, 3), np.float32))
        return buf.getvalue()
    if how == "ones-stale-checksum":  # the header of the good plate over other pixels
        return head + b"\n" + encode(np.ones((4, 6, 3), np.float32)).partition(b"\n")[2]
    if how == "flipped-bit":
        return head + b"\n" + body[: n - 5] + bytes([body[n - 5] ^ 1]) + body[n - 4 :]
    if how == "truncated":
        return good[: len(good) // 2]
    if how == "negative":
        return encode(-plate(1.0))
    raise AssertionError(how)


@pytest.mark.parametrize(
    "how", ["nan", "ones-no-checksum", "ones-stale-checksum", "flipped-bit", "truncated", "negative"]
)
def test_a_damaged_or_poisoned_strip_is_removed_with_one_warning(tmp_path, caplog, how):
    store = PlateStore(tmp_path)
    store.save("a", plate(1.0))
    (tmp_path / "a.plate").write_bytes(poisoned((tmp_path / "a.plate").read_bytes(), how))
    with caplog.at_level(logging.WARNING):
        assert store.load("a") is None
        assert store.load("a") is None  # gone: asked again, nothing to warn about
    assert not (tmp_path / "a.plate").exists()
    assert caplog.text.count("a.plate") == 1, caplog.text


def test_decode_says_what_is_wrong():
    good = encode(plate(1.0))
    assert np.array_equal(decode(good)[0], plate(1.0))
    for data, why in (
        (b"\x93NUMPY", "no plate header"),
        (poisoned(good, "flipped-bit"), "checksum"),
        (poisoned(good, "nan"), "NaN"),
    ):
        with pytest.raises(ValueError, match=why):
            decode(data)
    assert good.startswith(MAGIC)


def test_a_read_only_store_that_holds_plates_is_read_and_a_bad_one_warns_once(tmp_path, caplog):
    """``os.utime`` fails there: the plate is used all the same; a bad file that cannot be
    removed is warned about once per process, not per frame."""
    if os.getuid() == 0:
        pytest.skip("root writes into read-only folders")
    store = PlateStore(tmp_path)
    store.save("a", plate(1.0))
    (tmp_path / "bad.plate").write_bytes(b"junk")
    tmp_path.chmod(0o555)
    (tmp_path / "a.plate").chmod(0o444)
    try:
        assert store.load("a") is not None
        with caplog.at_level(logging.WARNING):
            for _ in range(3):
                assert store.load("bad") is None
        assert caplog.text.count("bad.plate") == 1
    finally:
        tmp_path.chmod(0o755)


def test_a_plate_is_read_when_its_times_cannot_be_set(tmp_path, monkeypatch):
    """As in a read-only cache filled before (the check above needs a user other than root)."""
    store = PlateStore(tmp_path)
    store.save("a", plate(1.0))

    def refuse(*_a, **_k):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "utime", refuse)
    back = store.load("a")
    assert back is not None and np.array_equal(back[0], plate(1.0))


def test_a_link_or_a_pipe_in_the_store_is_never_followed_nor_waited_on(tmp_path):
    """A strip replaced by a link to a named pipe hung the render; one linked to a file elsewhere
    would be read from there; a claim's lock linked out would create a file outside the store."""
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "victim.txt").write_text("keep me")
    store_dir = tmp_path / "plates"
    store = PlateStore(store_dir)
    store.save("good", plate(1.0))
    os.mkfifo(outside / "fifo")
    (store_dir / "piped.plate").symlink_to(outside / "fifo")
    (store_dir / "linked.plate").symlink_to(store_dir / "good.plate")
    os.mkfifo(store_dir / "fifo.plate")
    got = {}
    reader = threading.Thread(
        target=lambda: got.update({n: store.load(n) for n in ("piped", "linked", "fifo")}), daemon=True
    )
    reader.start()
    reader.join(timeout=10)
    assert not reader.is_alive(), "a plate read blocked on a pipe"
    assert got == {"piped": None, "linked": None, "fifo": None}
    assert stat.S_ISFIFO(os.stat(outside / "fifo").st_mode)  # the link went, never its target
    (store_dir / "a-0.lock").symlink_to(outside / "created-by-claim")
    (store_dir / "b-0.lock").symlink_to(outside / "victim.txt")
    for name in ("a-0", "b-0"):
        with store.claim(name, wait=True) as mine:
            assert mine  # rendered alone, as without a store
    assert not (outside / "created-by-claim").exists()
    assert (outside / "victim.txt").read_text() == "keep me"


def test_a_killed_writes_leftover_is_removed_once_stale(tmp_path):
    old, fresh = tmp_path / ".partial-a-1.plate", tmp_path / ".partial-b-2.plate"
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

"""Output writers that need no renderer: the GIF encoder."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image, ImageSequence

from pipeline.outputs.video import write_gif


def _noisy_clip(frames: int = 12, h: int = 48, w: int = 96, seed: int = 0) -> list[np.ndarray]:
    """A grey gradient with per-frame render-like noise and a bright square moving across it."""
    rng = np.random.default_rng(seed)
    base = np.linspace(60, 200, w)[None, :, None].repeat(h, 0).repeat(3, 2)
    clip = []
    for k in range(frames):
        img = base + rng.normal(0, 1.5, base.shape)
        x = 4 + 6 * k
        img[16:32, x : x + 12] = (240, 120, 30)
        clip.append(np.clip(np.rint(img), 0, 255).astype(np.uint8))
    return clip


def _decode(path) -> list[np.ndarray]:
    with Image.open(path) as gif:
        return [np.asarray(f.convert("RGB")).astype(int) for f in ImageSequence.Iterator(gif)]


def test_gif_hold_shrinks_noisy_clips_with_bounded_error(tmp_path):
    clip = _noisy_clip()
    exact = write_gif(clip, tmp_path / "exact.gif", fps=10, width=96, hold=0)
    held = write_gif(clip, tmp_path / "held.gif", fps=10, width=96, hold=4)
    assert held.stat().st_size < 0.7 * exact.stat().st_size
    for path in (exact, held):
        decoded = _decode(path)
        assert len(decoded) == len(clip)
        for frame, src in zip(decoded, clip):
            err = np.abs(frame - src.astype(int)).max(axis=-1)
            assert err.mean() < 4
            # the moving square is where it should be in every frame: nothing stale is held
            assert np.abs(frame[20:28] - src[20:28].astype(int)).max() <= 40


def test_a_gif_written_as_frames_come_indexes_them_once_its_palette_is_made(tmp_path):
    """The job's GIF: palette from the first frames, every later frame indexed on arrival (so
    nothing waits for the end in full colour), the same quality as a palette from all frames."""
    from pipeline.outputs.video import GifWriter

    clip = _noisy_clip()
    gif = GifWriter(tmp_path / "streamed.gif", fps=10, width=96, hold=4, palette_frames=9)
    for k, img in enumerate(clip):
        gif.add(img)
        assert (gif.palette is None) == (k < 8)
        assert len(gif.waiting) == (k + 1 if k < 8 else 0) and len(gif.indexed) == (0 if k < 8 else k + 1)
    assert not (tmp_path / "streamed.gif").exists()  # written by close, atomically
    streamed = _decode(gif.close())
    whole = _decode(write_gif(clip, tmp_path / "whole.gif", fps=10, width=96, hold=4))
    assert len(streamed) == len(whole) == len(clip)
    for a, b, src in zip(streamed, whole, clip):
        err_a, err_b = (np.abs(f - src.astype(int)).max(axis=-1).mean() for f in (a, b))
        assert err_a < 4 and err_a < err_b + 0.5
        assert np.abs(a[20:28] - src[20:28].astype(int)).max() <= 40  # the square is where it is


def test_gif_first_frame_has_no_transparent_holes(tmp_path):
    black_and_white = np.zeros((32, 64, 3), np.uint8)
    black_and_white[:, 32:] = 255
    path = write_gif([black_and_white, black_and_white], tmp_path / "bw.gif", fps=5, width=64)
    with Image.open(path) as gif:
        first = np.asarray(gif.convert("RGBA"))
    assert (first[..., 3] == 255).all()
    assert np.abs(first[..., :3].astype(int) - black_and_white).max() <= 2
    assert [f.shape for f in _decode(path)] == [(32, 64, 3)] * 2


def test_png_round_trips_pixels_and_metadata_fast_or_not(tmp_path):
    from pipeline.outputs.images import read_image, read_metadata, write_png

    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, (36, 64, 3), dtype=np.uint8)
    for fast in (False, True):
        path = write_png(tmp_path / f"f{fast}.png", img, {"mocap:render_key": "abc123"}, fast=fast)
        back = np.rint(read_image(path) * 255).astype(np.uint8)
        np.testing.assert_array_equal(back, img)
        as_stored = read_image(path, np.uint8)  # how a reused frame is read back
        assert as_stored.dtype == np.uint8
        np.testing.assert_array_equal(as_stored, img)
        assert read_metadata(path, "mocap:render_key") == "abc123"
    gray = write_png(tmp_path / "gray.png", img[..., 0])
    assert read_image(gray).shape[:2] == (36, 64)
    assert not list(tmp_path.glob(".partial-*"))


def test_the_fast_png_encoder_writes_valid_srgb_pngs_of_any_channel_count(tmp_path):
    """Frames are written by our own PNG encoder: Pillow (which checks every chunk's CRC) and
    OpenImageIO read back the pixels, the sRGB tag and the text chunks. Images with alpha go to
    libpng, whose associated-alpha convention OpenImageIO reads back."""
    from pipeline.outputs.images import png_bytes, read_image, read_metadata, write_png

    rng = np.random.default_rng(2)
    for c in (1, 2, 3, 4):
        img = rng.integers(0, 256, (5, 7, c), dtype=np.uint8)
        img[..., -1] = 255 if c in (2, 4) else img[..., -1]  # opaque: both alpha conventions agree
        path = write_png(tmp_path / f"c{c}.png", img, {"mocap:render_key": "k", "note": "café"}, fast=True)
        with Image.open(path) as im:
            im.load()
            assert im.mode == {1: "L", 2: "LA", 3: "RGB", 4: "RGBA"}[c]
            assert "srgb" in im.info and im.info["mocap:render_key"] == "k"
            np.testing.assert_array_equal(np.asarray(im).reshape(5, 7, c), img)
        np.testing.assert_array_equal(read_image(path, np.uint8).reshape(5, 7, c), img)
        assert read_metadata(path, "mocap:render_key") == "k"
    assert Image.open(tmp_path / "c3.png").info["note"] == "café"  # Latin-1 text
    with pytest.raises(ValueError, match="grey or RGB"):
        png_bytes(np.zeros((2, 2, 4), np.uint8))


def test_colours_hex_is_srgb_numbers_are_linear():
    import pytest

    from pipeline.colors import linear_to_srgb, parse_color, srgb_to_linear

    assert parse_color("#ffffff") == (1.0, 1.0, 1.0)
    mid = parse_color("#808080")
    assert abs(mid[0] - 0.2158605) < 1e-6  # sRGB 128 is about 21.6 % linear
    assert parse_color([0.2, 0.4, 0.6]) == (0.2, 0.4, 0.6)
    assert parse_color(0.5) == (0.5, 0.5, 0.5)
    x = np.linspace(0, 1, 101, dtype=np.float32)
    np.testing.assert_allclose(srgb_to_linear(linear_to_srgb(x)), x, atol=2e-6)
    for bad in ("blueish", "#12345", [0.1, 0.2], [0, 0, 2], True):
        with pytest.raises(ValueError, match="expected a colour"):
            parse_color(bad)


def test_the_srgb_table_matches_the_formula_and_clamps():
    from pipeline.colors import linear_to_srgb
    from pipeline.raster.srgb import linear_to_srgb8, to_uint8

    x = np.concatenate([np.linspace(-0.5, 1.5, 200_001, dtype=np.float32), [0.0, 1.0, 1e-7, 3.0, -1e9, 1e9]])
    got = linear_to_srgb8(x.reshape(-1, 1, 1)).ravel()
    want = to_uint8(linear_to_srgb(np.clip(x, 0.0, 1.0)))
    assert got.dtype == np.uint8
    assert np.abs(got.astype(int) - want).max() <= 1 and np.mean(got != want) < 1e-3
    assert (got[x <= 0] == 0).all() and (got[x >= 1] == 255).all()


def test_scene_templates_take_hex_colours_too():
    from pipeline.config.scene_template import load_template
    from pipeline.jobs.plan import to_look

    t = load_template("studio", {"ground": {"colors": ["#ffffff", 0.25]}, "background": "#000000"})
    assert t.ground.colors == [(1.0, 1.0, 1.0), (0.25, 0.25, 0.25)]
    assert to_look(t).background_color() == (0.0, 0.0, 0.0)
    assert to_look(t).ground.colors == ((1.0, 1.0, 1.0), (0.25, 0.25, 0.25))


@pytest.mark.parametrize("font", ["DroidSans", "DroidSans-Bold"])
def test_text_from_cached_glyphs_is_what_openimageio_draws(font):
    """Frame counters change every frame, so their masks are put together from cached glyphs;
    they must equal OpenImageIO's own rendering of the whole string, pixel for pixel (kerning
    pairs, overlapping glyph boxes, leading and trailing spaces, every printable character)."""
    from pipeline.raster.text import _render_mask, text_mask, text_size

    texts = [
        "frame 12/74   0.48 s   input frame 11.0",
        "frame 0/74   0.00 s   input frames 0.0 | 0.0",
        "AVA Tyre fjord ffi",
        "  lead",
        "trail  ",
        "".join(map(chr, range(32, 127))),
        "x",
    ]
    for text in texts:
        for size in (9, 16, 22, 31):
            mask, dx, dy = text_mask.__wrapped__(text, size, font)
            ref = _render_mask(text, size, font, text_size(text, size, font)[0] + size, 2 * size, dx, dy)
            assert mask.shape == ref.shape and np.array_equal(mask, ref), (text, size)
    # anything else is drawn by OpenImageIO itself
    mask, dx, dy = text_mask.__wrapped__("café → 2", 16, font)
    assert mask.max() > 0.9


def test_latex_and_markdown_tables_escape_every_special_character():
    """BVH bone names hold ``>`` (``RightHand>End``); a user's foot label may hold anything."""
    from pipeline.outputs.tables import latex_text, markdown_text

    rows = [{"bone": "RightHand>End", "foot": "l|r ^{x}~ 50% & #1 $ \\ <a>"}]
    tex = latex_text(rows, ["bone", "foot"])
    body = tex.splitlines()[4]
    assert body == (
        r"RightHand\textgreater{}End & l\textbar{}r \textasciicircum{}\{x\}\textasciitilde{} 50\% \& \#1 "
        r"\$ \textbackslash{} \textless{}a\textgreater{} \\"
    )
    md = markdown_text(rows, ["bone", "foot"])
    assert md.splitlines()[2] == r"| RightHand>End | l\|r ^{x}~ 50% & #1 $ \\ <a> |"
    assert md.splitlines()[2].replace(r"\|", "").count("|") == 3  # three cell borders: two cells


def test_a_full_disk_during_the_video_names_the_video(tmp_path):
    """It named ``.partial-clip-XXXX.mp4``, a file the user never asked for."""
    import errno

    from pipeline.outputs.video import Mp4Writer

    mp4 = Mp4Writer(tmp_path / "clip.mp4", 30)
    mp4.add(np.zeros((16, 16, 3), np.uint8))

    def full(packet):
        raise OSError(errno.ENOSPC, "No space left on device", str(mp4._tmp))

    container = mp4._container
    mp4._container = type("Full", (), {"mux": staticmethod(full), "close": container.close})()
    with pytest.raises(OSError) as err:
        for _ in range(40):
            mp4.add(np.zeros((16, 16, 3), np.uint8))
        mp4.close()
    assert err.value.errno == errno.ENOSPC and err.value.filename == str(tmp_path / "clip.mp4")
    mp4.abort()
    assert [p.name for p in tmp_path.iterdir()] == []  # the temporary file went too


def test_a_joint_that_never_moves_plots_without_a_warning(recwarn):
    """matplotlib warned of identical y limits for a flat speed curve."""
    import warnings

    from pipeline.kinematics.fk import forward_kinematics
    from pipeline.mocap import demo_paths
    from pipeline.mocap.amc import read_amc
    from pipeline.mocap.asf import read_asf
    from pipeline.outputs.figures import joint_speed_figure
    from pipeline.timewarp.timemap import identity

    asf, amc = demo_paths()
    motion = read_amc(amc, read_asf(asf))
    still = type(motion)(
        motion.skeleton, np.repeat(motion.channels[:1], 10, axis=0), np.arange(10), motion.fps, motion.source
    )
    poses = forward_kinematics(still)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = joint_speed_figure(poses, poses, "rwrist", identity(10, motion.fps))
    assert fig is not None

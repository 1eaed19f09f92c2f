"""Background plates and crop windows (pipeline.rendering.plate): the same pictures, fewer rays.

Quality is measured against 1024-spp full frames, in 8-bit sRGB, at small sizes so the suite
stays quick; a composited frame must be at least as close to that reference as today's full
frame at the same spp, with no seam where the window meets the plate.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.config.load import load_config
from pipeline.jobs.plan import make_plan
from pipeline.raster.srgb import linear_to_srgb8
from pipeline.rendering import plate as pl

pytestmark = pytest.mark.render
SMALL = ["render.resolution=[640,180]", "render.spp=8", "view.layout=side_by_side"]


def plan_of(*sets: str, config=None):
    return make_plan(load_config(config, [*SMALL, *sets]))


def renders(plan, spp: int | None = None, plates: bool = True):
    """A frame renderer of ``plan``'s job: at ``spp`` (the windows stay the plan's), with or
    without plates."""
    from pipeline.rendering.views import FrameRenderer

    job = plan.job
    if spp is not None:
        job = dataclasses.replace(job, settings=dataclasses.replace(job.settings, spp=spp))
    if not plates:
        job = dataclasses.replace(job, plate=None)
    return FrameRenderer(job, denoise=False)


def srgb(panels) -> np.ndarray:
    return np.concatenate([linear_to_srgb8(p) for p in panels], axis=1).astype(np.float64)


def psnr(a: np.ndarray, ref: np.ndarray) -> float:
    return float(10 * np.log10(255.0**2 / np.mean((a - ref) ** 2)))


def test_a_window_shows_what_the_full_frame_shows_there(variant):
    """The principal point moves the view: a window at (x0, y0) equals the full render's pixels
    there, to the noise of 256 spp (the wrong sign would be off by the whole offset)."""
    plan = plan_of()
    fr = renders(plan, plates=False)
    r, cam, fig = fr.scenes[0], plan.job.cameras[0], plan.job.scenes[0][0]
    from pipeline.geometry.capsules import rig_mesh

    pos, nrm = rig_mesh(plan.job.rig, fig.poses[[30]])
    r.update([(pos[0], nrm[0])], cam.origin[30], cam.target[30], cam.up, cam.half_height)
    full = linear_to_srgb8(r.render(3, 256)).astype(float)
    x0, y0, w, h = 90, 40, 112, 96
    r.set_window((x0, y0, w, h))
    r.update([(pos[0], nrm[0])], cam.origin[30], cam.target[30], cam.up, cam.half_height)
    window = linear_to_srgb8(r.render(3, 256)).astype(float)
    assert window.shape == (h, w, 3)
    assert np.abs(window - full[y0 : y0 + h, x0 : x0 + w]).mean() < 1.0
    assert abs((window - full[y0 : y0 + h, x0 : x0 + w]).mean()) < 0.2


CLIPS = {
    "demo": ([], None),
    "punch_kick": (
        [
            "motion.asf=data:nycu_ca2022_hw2/skeleton.asf",
            "motion.amc=data:nycu_ca2022_hw2/punch_kick.amc",
            "warp.keys=['160:150']",
        ],
        None,
    ),
    "walk": (
        [
            "motion.asf=data:cmu_02/02.asf",
            "motion.amc=data:cmu_02/02_01.amc",
            "warp.keys=['120:90']",
            "camera.preset=side",
        ],
        None,
    ),
}


@pytest.mark.parametrize("clip", sorted(CLIPS))
def test_composited_frames_are_at_least_as_close_to_1024_spp_as_full_frames(clip, request, variant):
    """PSNR against a 1024-spp full frame: the composite's is higher (its background is the
    plate's), and a 4-pixel band just outside the window (where a seam would show: darkening the
    plate lacks) errs no more than 10 % above the window's inside."""
    sets, _ = CLIPS[clip]
    if clip != "demo":
        request.getfixturevalue("mocap_dir")
    plan = plan_of(*sets)
    assert plan.job.plate.used, plan.job.plate.reason
    j = plan.n_output // 2
    ref = srgb(renders(plan, 1024, plates=False).render_panels(j, 11)[0])
    full = srgb(renders(plan, plates=False).render_panels(j, 5)[0])
    comp = srgb(renders(plan).render_panels(j, 5)[0])
    assert psnr(comp, ref) >= psnr(full, ref)
    checked = 0
    for k, windows in enumerate(plan.job.plate.windows):
        x0, y0, w, h = windows.at(j)
        panel = slice(k * plan.job.settings.width, (k + 1) * plan.job.settings.width)
        err = np.abs(comp - ref)[:, panel].mean(axis=-1)
        inside = np.zeros(err.shape, bool)
        inside[y0 : y0 + h, x0 : x0 + w] = True
        grown = np.zeros(err.shape, bool)
        grown[max(0, y0 - 4) : y0 + h + 4, max(0, x0 - 4) : x0 + w + 4] = True
        band = grown & ~inside
        if band.sum() < 50:
            continue  # the window reaches the panel's edges
        checked += 1
        assert err[band].mean() <= 1.1 * err[inside].mean()
        signed = (comp - ref)[:, panel].mean(axis=-1)
        for side, strip in bands_outside(signed, (x0, y0, w, h), 4).items():
            assert abs(strip.mean()) < pl.HALF_LEVEL, side  # no step in brightness at the border
    assert checked, "every window reached the panel's edges: no border to check"


def test_the_plate_alone_measures_50_db_against_1024_spp_on_every_shipped_look(variant):
    from pipeline.config.scene_template import available_templates

    for look in available_templates():
        plan = plan_of(f"scene.template={look}", "render.plate=auto")
        fr = renders(plan)
        plate = linear_to_srgb8(fr.plate(0).image).astype(float)
        ref_job = dataclasses.replace(plan.job, plate=dataclasses.replace(plan.job.plate, spp=1024))
        from pipeline.rendering.views import FrameRenderer

        ref = linear_to_srgb8(FrameRenderer(ref_job, denoise=False).plate(0).image).astype(float)
        assert psnr(plate, ref) >= 50.0, look


def bands_outside(image: np.ndarray, at: tuple[int, int, int, int], width: int = 8) -> dict[str, np.ndarray]:
    """The strips of ``image`` ``width`` pixels wide just outside each side of the window ``at``
    (the sides the panel has room for)."""
    x0, y0, w, h = at
    H, W = image.shape[:2]
    sides = {
        "top": image[max(0, y0 - width) : y0, x0 : x0 + w],
        "bottom": image[y0 + h : min(H, y0 + h + width), x0 : x0 + w],
        "left": image[y0 : y0 + h, max(0, x0 - width) : x0],
        "right": image[y0 : y0 + h, x0 + w : min(W, x0 + w + width)],
    }
    return {k: v for k, v in sides.items() if v.size and min(v.shape[:2]) >= width // 2}


@pytest.mark.parametrize("look", ["studio", "white"])
def test_beyond_the_reach_the_figure_darkens_the_floor_by_under_half_a_level(look, variant):
    """The margin, checked where it was derived: just outside each side of the frame's window
    (the figure, its footprint and shadow grown by the reach) the floor with the figure differs
    from the plate by under half a level on average, so pasting the window into the plate leaves
    no visible step. (Without the reach, the white look's floor under the window is a level darker.)"""
    plan = plan_of(f"scene.template={look}", "view.layout=single")
    job, j = plan.job, 40
    with_figure = srgb(renders(plan, 1024, plates=False).render_panels(j, 1)[0])
    plate = srgb([renders(plan, 1024).plate(0).image])
    darker = (plate - with_figure).mean(axis=-1)
    sides = bands_outside(darker, job.plate.windows[0].at(j))
    assert sides
    for side, strip in sides.items():
        assert strip.mean() < pl.HALF_LEVEL, side


def test_frames_with_plates_are_the_same_bytes_every_time(variant):
    plan = plan_of()
    a = renders(plan).frame(20).image
    b = renders(plan).frame(20).image
    assert np.array_equal(a, b)


def test_where_a_plate_cannot_help_the_frames_are_full_and_the_plan_says_why():
    assert plan_of("camera.preset=follow").job.plate.reason == "the camera moves"
    assert plan_of("camera.preset=turntable").job.plate.reason == "the camera moves"
    assert not plan_of("camera.preset=blueprint").job.plate.used
    assert plan_of("render.plate=off").job.plate.reason == "render.plate is off"
    assert plan_of("camera.distance=1.2").job.plate.reason == "the figures' windows would cover most of the panel"


def test_a_low_sun_grows_the_window_over_the_long_shadow():
    """A sun to the side of the view: at 20 degrees the shadow is nearly three times as long as
    the figure is tall, and every joint's shadow that falls in the panel falls in its frame's
    window; at 8 degrees the shadow crosses most of the panel, which is then rendered whole."""
    from pipeline.rendering.camera import project

    side = "scene.overrides.environment.sun.azimuth=125"  # across the view: the shadow runs sideways
    high = plan_of(side, "scene.overrides.environment.sun.elevation=60")
    low = plan_of(side, "scene.overrides.environment.sun.elevation=20")
    assert low.job.plate.used, low.job.plate.reason
    (wh, hh), (wl, hl) = high.job.plate.windows[0].largest, low.job.plate.windows[0].largest
    assert wl * hl > wh * hh
    job, (sun,) = low.job, pl._suns(low.job.look)
    fig, cam, windows = job.scenes[0][0], job.cameras[0], job.plate.windows[0]
    w, h = job.settings.width, job.settings.height
    for j in range(0, low.n_output, 5):
        joints = np.concatenate([fig.poses.start[j], fig.poses.end[j]])
        px = project(cam, j, joints - ((joints[:, 1] - job.ground) / sun[1])[:, None] * sun, w, h)
        px = px[(px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)]
        x0, y0, ww, hh = windows.at(j)
        assert (px[:, 0] >= x0).all() and (px[:, 0] <= x0 + ww).all(), j
        assert (px[:, 1] >= y0).all() and (px[:, 1] <= y0 + hh).all(), j
    lowest = plan_of(side, "scene.overrides.environment.sun.elevation=8").job.plate
    assert lowest.reason == "the figures' windows would cover most of the panel"


def test_a_figure_walking_across_the_panel_has_its_window_follow_it(mocap_dir):
    plan = plan_of(
        "motion.asf=data:cmu_02/02.asf",
        "motion.amc=data:cmu_02/02_01.amc",
        "camera.preset=side",
        "warp.keys=['120:90']",
    )
    windows = plan.job.plate.windows[0]
    xs = windows.offsets[:, 0]
    assert xs.max() - xs.min() > windows.largest[0] // 2  # it moves more than half its width
    cam, fig = plan.job.cameras[0], plan.job.scenes[0][0]
    w, h = plan.job.settings.width, plan.job.settings.height
    from pipeline.rendering.camera import project

    for j in range(0, plan.n_output, 7):  # every joint of every frame inside its window
        x0, y0, ww, hh = windows.at(j)
        px = project(cam, j, np.concatenate([fig.poses.start[j], fig.poses.end[j]]), w, h)
        assert (px[:, 0] >= x0).all() and (px[:, 0] <= x0 + ww).all()
        assert (px[:, 1] >= y0).all() and (px[:, 1] <= y0 + hh).all()


@pytest.mark.parametrize("preset, used", [("three_quarter", True), ("follow", False)])
def test_the_manifest_says_whether_plates_were_used_and_why(tmp_path, preset, used, variant, monkeypatch):
    """And how many this run rendered: the second run reads the plate the first one stored, and
    its frames are the same bytes."""
    import json

    from pipeline.cli import main

    monkeypatch.setenv("MOCAP_CACHE_DIR", str(tmp_path / "cache"))
    args = [
        "render",
        "--set",
        "render.resolution=[320,120]",
        "--set",
        "render.spp=1",
        "--set",
        "frames.stop=2",
        "--set",
        f"camera.preset={preset}",
        "--set",
        "outputs.gif=false",
        "--set",
        "outputs.onion_skin=false",
        "--out-dir",
        str(tmp_path / "out"),
        "--workers",
        "1",
        "--no-progress",
    ]
    frame = tmp_path / "out/demo/frames/frame_00001.png"
    runs = []
    for again in (False, True):
        assert main(args + (["--force"] if again else [])) == 0
        runs.append((json.loads((tmp_path / "out/demo/manifest.json").read_text())["plate"], frame.read_bytes()))
    (plate, first), (second, again) = runs
    assert plate["used"] is used
    assert plate["reason"] == ("a fixed camera" if used else "the camera moves")
    if used:
        assert plate["spp"] == pl.PLATE_SPP and 1 <= len(plate["window_sizes"]) <= pl.MAX_SIZES
        # both panels share the camera: one plate, all its strips rendered by the one worker
        assert plate["strips_rendered"] == plate["strips"] == pl.PLATE_STRIPS and second["strips_rendered"] == 0
        assert len(list((tmp_path / "cache/plates").glob("*.plate"))) == pl.PLATE_STRIPS
    else:
        assert "strips_rendered" not in plate
    assert first == again


def test_warps_of_one_take_share_their_framing_and_their_plate():
    """A fixed camera frames the whole take, not the shown frames: every warp of a sweep is seen
    from the same place (clips line up side by side in a figure) and reads one stored plate."""
    a, b = plan_of("warp.keys=['100:80']"), plan_of("warp.keys=['130:200']", "warp.curve=linear")
    assert not np.array_equal(a.job.scenes[1][0].poses.end, b.job.scenes[1][0].poses.end)  # other frames shown
    for ca, cb in zip(a.job.cameras + b.job.cameras, b.job.cameras + a.job.cameras):
        assert np.array_equal(ca.origin[0], cb.origin[0]) and np.array_equal(ca.target[0], cb.target[0])
        assert ca.half_height == cb.half_height
    assert a.job.ground == b.job.ground
    follow = plan_of("camera.preset=follow").job.cameras  # a moving camera still follows what is shown
    assert not np.array_equal(follow[0].target, follow[1].target)


def test_a_stored_plate_is_the_rendered_one_to_the_bit(tmp_path, variant, monkeypatch):
    from pipeline.rendering import views
    from pipeline.rendering.plate_store import PlateStore

    store, plan = PlateStore(tmp_path), plan_of("render.spp=2")
    first = views.FrameRenderer(plan.job, denoise=False, plates=store)
    made = first.frame(20)
    assert made.strips_rendered == pl.PLATE_STRIPS and made.plate.wall > 0
    assert first.frame(21).strips_rendered == 0  # kept in the process
    second = views.FrameRenderer(plan.job, denoise=False, plates=store)
    read = second.frame(20)
    assert read.strips_rendered == 0 and second.plates_made == {"rendered": 0, "loaded": pl.PLATE_STRIPS}
    assert np.array_equal(read.image, made.image)
    alone = views.FrameRenderer(plan.job, denoise=False)  # no store: the same strips, rendered here
    assert np.array_equal(alone.frame(20).image, made.image)


def test_plate_strips_cover_the_rows_once_in_at_most_two_heights():
    for height in (360, 180, 97, 3, 1):
        strips = pl.plate_strips(height)
        assert strips[0][0] == 0 and sum(h for _, h in strips) == height
        assert all(y0 + h == nxt for (y0, h), (nxt, _) in zip(strips, strips[1:]))
        assert len({h for _, h in strips}) <= 2 and all(h > 0 for _, h in strips)


def test_workers_share_a_plates_strips_and_a_dead_ones_strip_is_rendered_by_another(tmp_path, variant, monkeypatch):
    """Two renderers of one clip on one store, as two workers: strips 0 and 2 are in the store
    and strip 1 is claimed by a worker that then dies (its claim released) without rendering it.
    The other renders 3, waits for 1, then renders it; the plate is the one a lone renderer
    makes, strip for strip."""
    import threading
    import time

    from pipeline.rendering import views
    from pipeline.rendering.plate_source import plate_key
    from pipeline.rendering.plate_store import PlateStore, digest

    store, plan = PlateStore(tmp_path), plan_of("render.spp=1")
    expected = views.FrameRenderer(plan.job, denoise=False).plate(0).image
    fr = views.FrameRenderer(plan.job, denoise=False, plates=store)
    name, strips = digest(plate_key(plan.job, 0), fr.plates.where), pl.plate_strips(plan.job.settings.height)
    for i in (0, 2):
        store.save(f"{name}-{i}", fr._render_strip(0, strips[i], i))
    got = {}
    with store.claim(f"{name}-1", wait=False) as held:
        assert held
        worker = threading.Thread(target=lambda: got.update(plate=fr.plate(0).image))
        worker.start()
        deadline = time.monotonic() + 60
        while not (tmp_path / f"{name}-3.plate").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        worker.join(timeout=0.5)
        assert worker.is_alive() and not (tmp_path / f"{name}-1.plate").exists()  # 3 done, waiting for 1
    worker.join(timeout=60)
    assert np.array_equal(got["plate"], expected)
    assert fr.plates_made == {"rendered": 2, "loaded": 2}  # 3 and 1 (0 and 2 were rendered by hand above)

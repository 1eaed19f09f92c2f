"""Rendering: deterministic, pixels where the camera says, layouts, labels, both variants."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from pipeline.colors import linear_to_srgb
from pipeline.config.load import load_config
from pipeline.jobs.plan import make_plan
from pipeline.outputs.images import read_image
from pipeline.rendering.camera import project
from pipeline.rendering.settings import effective_spp

pytestmark = pytest.mark.render

SMALL = ["render.resolution=[320,90]", "render.spp=16"]


def plan_of(*sets):
    return make_plan(load_config(None, [*SMALL, *sets]))


@pytest.fixture(scope="module")
def renderer_of(variant):
    """The frame renderer of a plan's render job."""
    from pipeline.rendering.views import FrameRenderer

    return lambda plan, **kwargs: FrameRenderer(plan.job, **kwargs)


def with_rig(plan, rig):
    """``plan`` drawing its figures with ``rig``."""
    import dataclasses

    return dataclasses.replace(plan, job=dataclasses.replace(plan.job, rig=rig))


def test_the_same_frame_renders_identically(renderer_of):
    plan = plan_of()
    a = renderer_of(plan).frame(30)
    b = renderer_of(plan).frame(30)  # a new scene, built from scratch
    c = renderer_of(plan)
    c.frame(5)
    np.testing.assert_array_equal(a.linear, b.linear)
    np.testing.assert_array_equal(a.linear, c.frame(30).linear)  # updated to the frame == built at it
    assert a.image.dtype == np.uint8 and a.image.shape == (90, 320, 3)


def test_the_background_fills_what_the_scene_leaves_uncovered(renderer_of):
    r = renderer_of(plan_of()).scenes[0]
    assert r.background is not None  # the demo's studio has a flat backdrop
    rgba = np.random.default_rng(1).random((9, 16, 4), dtype=np.float32)
    rgba[0, 0, 3], rgba[0, 1, 3] = 1.0, 0.0
    out = r.fill_background(rgba)
    np.testing.assert_array_equal(out, rgba[..., :3] + (1.0 - rgba[..., 3:4]) * r.background)
    np.testing.assert_array_equal(out[0, 0], rgba[0, 0, :3])  # covered: the render's own colour
    np.testing.assert_allclose(out[0, 1], rgba[0, 1, :3] + r.background, rtol=1e-6)
    import drjit as dr
    import mitsuba as mi

    film = mi.TensorXf(rgba)  # as mi.render returns it: a JIT variant fills it with Dr.Jit
    assert dr.is_jit_v(film) == mi.variant().startswith(("llvm", "cuda"))
    jit = r.fill_background(film)
    assert jit.shape == (9, 16, 3) and jit.dtype == np.float32
    np.testing.assert_array_equal(jit.view(np.uint32), out.view(np.uint32))  # the same bits


def test_open_capsule_ends_render_as_closed_ones(renderer_of):
    """An opaque figure's buried capsule ends are left open (half the triangles); nothing shows."""
    plan = plan_of("render.resolution=[480,270]")
    closed = with_rig(plan, plan.rig.closed())
    assert len(plan.rig.faces) < 0.6 * len(closed.rig.faces)
    for j in (10, 45):
        a, b = renderer_of(plan).frame(j).linear, renderer_of(closed).frame(j).linear
        differ = np.abs(a - b).max(axis=-1) > 1e-6
        assert differ.sum() <= 2, f"frame {j}: {differ.sum()} pixels differ"  # a grazing ray at most
    overlay = plan_of("view.layout=overlay")  # see-through original: every end stays closed
    assert overlay.rig.see_through
    assert not plan_of("view.layout=overlay", "view.overlay_opacity=1").rig.see_through  # both opaque
    seen_open = with_rig(overlay, plan.rig)  # as if it had opened them
    a, b = renderer_of(overlay).frame(45).linear, renderer_of(seen_open).frame(45).linear
    assert (np.abs(a - b).max(axis=-1) > 1e-6).sum() > 20  # the open rims would show through (57 px)

    from pipeline.jobs.plan import camera_spec
    from pipeline.rendering.onion import onion_skin

    def onion(p):
        return onion_skin(p.job, 3, (256, 96), 4, camera_spec(p.loaded), "transparent").image

    np.testing.assert_array_equal(onion(plan), onion(closed))  # a see-through onion skin closes them


def test_skeleton_pixels_are_where_the_camera_projects_the_joints(renderer_of):
    plan = plan_of("view.layout=single", "view.show=original", "scene.template=white", "render.resolution=[480,270]")
    j = 40
    img = linear_to_srgb(renderer_of(plan).frame(j, labels=False).linear)
    # the white scene is grey-white; the skeleton is blue: blue clearly above red
    mask = (img[..., 2] - img[..., 0]) > 0.15
    assert 0.01 < mask.mean() < 0.5
    poses = plan.scenes[0][0].poses
    pts = np.concatenate([poses.start[j], poses.end[j]])
    px = project(plan.cameras[0], j, pts, 480, 270)
    h, w = mask.shape
    dilated = mask.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            dilated |= np.roll(np.roll(mask, dy, 0), dx, 1)
    inside = [dilated[int(y), int(x)] for x, y in px if 0 <= x < w and 0 <= y < h]
    assert len(inside) == len(px) and all(inside)  # every joint's centre is on the skeleton
    # and the skeleton's pixels are near the projected joints (within the thickest radius)
    ys, xs = np.nonzero(mask)
    pad = 0.1 * h
    assert xs.min() >= px[:, 0].min() - pad and xs.max() <= px[:, 0].max() + pad
    assert ys.min() >= px[:, 1].min() - pad and ys.max() <= px[:, 1].max() + pad


def test_side_by_side_has_two_labelled_panels(renderer_of):
    plan = plan_of("render.resolution=[640,180]")
    r = renderer_of(plan)
    labelled = r.frame(10).image.astype(int)
    bare = r.frame(10, labels=False).image.astype(int)
    assert labelled.shape == (180, 640, 3)
    diff = np.abs(labelled - bare).max(axis=-1) > 40
    for x0 in (0, 320):  # each panel: a title at the top left, a counter at the bottom left
        assert diff[:30, x0 : x0 + 120].sum() > 50
        assert diff[-25:, x0 : x0 + 200].sum() > 50
        assert diff[40:-40, x0 + 160 : x0 + 320].sum() == 0  # nothing drawn over the middle
    # the two panels show different colours: blue original, orange warped
    left, right = bare[:, :320].reshape(-1, 3), bare[:, 320:].reshape(-1, 3)
    assert np.sum((left[:, 2] - left[:, 0]) > 40) > 200 and np.sum((left[:, 0] - left[:, 2]) > 60) < 20
    assert np.sum((right[:, 0] - right[:, 2]) > 60) > 200 and np.sum((right[:, 2] - right[:, 0]) > 40) < 20


def test_overlay_shows_both_colours_in_one_scene(renderer_of):
    plan = plan_of("view.layout=overlay", "render.resolution=[320,180]", "view.overlay_opacity=1.0")
    assert len(plan.scenes) == 1 and len(plan.scenes[0]) == 2
    img = renderer_of(plan).frame(20, labels=False).image.astype(int).reshape(-1, 3)
    assert np.sum((img[:, 2] - img[:, 0]) > 40) > 100  # blue original
    assert np.sum((img[:, 0] - img[:, 2]) > 60) > 100  # orange warped


def test_a_recoloured_scene_renders_as_one_built_in_that_colour(renderer_of):
    """The onion skin reuses one scene for both motions: set_colors must equal a fresh build."""
    from pipeline.geometry.capsules import rig_mesh
    from pipeline.rendering.renderer import SceneRenderer
    from pipeline.rendering.scene import MeshSpec

    plan = plan_of()
    cam, poses = plan.cameras[0], plan.scenes[0][0].poses
    pos, nrm = rig_mesh(plan.rig, poses[[20]])

    def scene(color):
        return SceneRenderer(
            plan.job.look,
            [MeshSpec("fig", plan.rig.faces, plan.rig.n_vertices, color)],
            plan.settings,
            plan.job.ground,
            cam.fov,
            cam.orthographic,
        )

    def shot(r):
        r.update([(pos[0], nrm[0])], cam.origin[20], cam.target[20], cam.up, cam.half_height)
        return r.render(seed=3)

    reused = scene((0.1, 0.3, 0.9))
    blue = shot(reused)
    reused.set_colors([(0.9, 0.5, 0.1)])
    orange = shot(reused)
    np.testing.assert_array_equal(orange, shot(scene((0.9, 0.5, 0.1))))
    assert np.abs(orange - blue).max() > 0.1  # the colour really changed
    with pytest.raises(ValueError):
        reused.set_colors([(1, 1, 1), (0, 0, 0)])  # one colour per mesh


def test_orthographic_and_track_cameras_render(renderer_of):
    for preset in ("blueprint", "follow", "turntable"):
        plan = plan_of(f"camera.preset={preset}")
        img = renderer_of(plan).frame(30, labels=False).linear
        assert np.isfinite(img).all() and img.std() > 0.01


def test_effective_spp_matches_mitsuba(variant):
    import mitsuba as mi

    for sampler in ("multijitter", "ldsampler", "stratified", "independent"):
        for n in (1, 5, 8, 17, 32, 100, 128):
            assert effective_spp(sampler, n) == mi.load_dict({"type": sampler, "sample_count": n}).sample_count()


def _render_in_subprocess(variant_name, out):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pipeline",
            "-q",
            "render-frame",
            *sum((["--set", s] for s in SMALL), []),
            "--set",
            "render.spp=64",
            "--set",
            f"render.variant={variant_name}",
            "--frame",
            "20",
            "--no-labels",
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    return read_image(out)


def test_both_variants_agree_within_their_noise(tmp_path, variant):
    """scalar_rgb and llvm_ad_rgb draw different random samples, so they differ by Monte Carlo
    noise only: measured 40 dB at 32 spp and 44-50 dB at 64-128 spp on this scene."""
    scalar = _render_in_subprocess("scalar_rgb", tmp_path / "scalar.exr")
    if variant.variant != "llvm_ad_rgb":
        pytest.skip(f"llvm_ad_rgb is not available here ({variant.reason}); scalar_rgb rendered")
    llvm = _render_in_subprocess("llvm_ad_rgb", tmp_path / "llvm.exr")
    a, b = linear_to_srgb(llvm), linear_to_srgb(scalar)
    psnr = 10 * np.log10(1.0 / np.mean((a - b) ** 2))
    assert psnr > 38.0
    assert np.abs(a - b).mean() < 0.01
    assert np.abs(a.mean() - b.mean()) < 0.003  # the same light and exposure


def test_llvm_probe_is_kept_on_disk_per_library(tmp_path, monkeypatch):
    """A probe runs once per library file: the answer is read back, and a changed file probes again."""
    import subprocess

    from pipeline.rendering import variant as v

    monkeypatch.setenv("MOCAP_CACHE_DIR", str(tmp_path / "cache"))
    lib = tmp_path / "libLLVM.so.99"
    lib.write_bytes(b"not a library")
    calls = []
    real_run = subprocess.run

    def counting_run(*args, **kwargs):
        calls.append(args)
        return real_run(*args, **kwargs)

    monkeypatch.setattr(v.subprocess, "run", counting_run)
    first = v.probe_llvm.__wrapped__(str(lib))
    assert first[0] is False and first[1]  # an unloadable library fails, with the child's last words
    assert v.probe_llvm.__wrapped__(str(lib)) == first
    assert len(calls) == 1
    assert (tmp_path / "cache" / "llvm-probe.json").is_file()
    lib.write_bytes(b"another build, other size")
    assert v.probe_llvm.__wrapped__(str(lib))[0] is False
    assert len(calls) == 2


def test_the_denoiser_clears_see_through_speckle(renderer_of):
    """Overlay with a see-through original at low spp: OIDN must bring it closer to a converged render."""
    pytest.importorskip("mitsuba_oidn")
    from pipeline.bench.render_bench import psnr

    plan = plan_of(
        "view.layout=overlay",
        "view.overlay_opacity=0.5",
        "render.resolution=[160,90]",
        "render.spp=4",
        "render.plate=off",
    )  # the reference below is a whole frame of the same scene
    raw = renderer_of(plan, denoise=False)
    raw.frame(30)
    reference = raw.scenes[0].render(seed=11, spp=512)
    noisy = raw.render_panels(30, 3)[0][0]
    clean = renderer_of(plan, denoise=True).render_panels(30, 3)[0][0]
    assert clean.shape == noisy.shape and np.isfinite(clean).all()
    assert psnr(clean, reference) > psnr(noisy, reference) + 2.0


def test_the_onion_skin_follows_the_denoise_setting(variant):
    pytest.importorskip("mitsuba_oidn")
    from pipeline.jobs.plan import camera_spec
    from pipeline.rendering.onion import onion_skin

    sets = ["outputs.onion_skin.fade=transparent"]
    plain, denoised = (plan_of(*sets, f"render.denoise={d}") for d in ("false", "true"))
    a = onion_skin(plain.job, 3, (128, 48), 2, camera_spec(plain.loaded), "transparent")
    b = onion_skin(denoised.job, 3, (128, 48), 2, camera_spec(denoised.loaded), "transparent")
    assert a.image.shape == b.image.shape == (48, 128, 3)
    assert not np.array_equal(a.panels[0], b.panels[0])  # the second went through the denoiser
    # denoising smooths: less pixel-to-pixel variation than the raw render
    assert np.abs(np.diff(b.panels[0], axis=1)).mean() < np.abs(np.diff(a.panels[0], axis=1)).mean()

"""The Python API as a notebook or a script calls it (docs/api.md): ``import pipeline as mp``."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import pipeline as mp


def test_importing_the_package_loads_nothing_until_a_name_is_used():
    code = (
        "import sys, pipeline\n"
        "assert not [m for m in ('numpy', 'pydantic', 'mitsuba') if m in sys.modules], sys.modules.keys()\n"
        "pipeline.forward_kinematics\n"
        "assert 'numpy' in sys.modules and 'mitsuba' not in sys.modules\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_every_exported_name_is_there():
    assert set(mp.__all__) <= set(dir(mp))
    for name in mp.__all__:
        assert getattr(mp, name) is not None, name
    with pytest.raises(AttributeError):
        mp.not_a_name  # noqa: B018


def test_load_motion_reads_asf_amc_bvh_and_an_amc_beside_its_only_asf(tmp_path, mocap_dir):
    asf, amc = mp.demo_paths()
    skel, motion = mp.load_motion(asf, amc)
    assert isinstance(skel, mp.Skeleton) and isinstance(motion, mp.Motion) and motion.skeleton is skel
    (tmp_path / "s.asf").write_bytes(asf.read_bytes())
    (tmp_path / "m.amc").write_bytes(amc.read_bytes())
    _, alone = mp.load_motion(tmp_path / "m.amc")
    assert np.array_equal(alone.channels, motion.channels)
    (tmp_path / "other.asf").write_bytes(asf.read_bytes())
    with pytest.raises(mp.InputError, match="pass the skeleton"):
        mp.load_motion(tmp_path / "m.amc")
    bvh = next((mocap_dir / "bvh").rglob("*.bvh"))
    skel, motion = mp.load_motion(bvh)
    assert skel.bvh is not None and motion.n_frames >= 1
    poses = mp.forward_kinematics(motion)
    assert poses.end.shape == (motion.n_frames, skel.n_bones, 3) and np.isfinite(poses.end).all()


def test_a_warp_spec_has_a_public_constructor_validated_as_a_config_is():
    spec = mp.warp_spec(keys=["110:80"], curve="smooth", fps=30)
    assert isinstance(spec, mp.WarpSpec) and spec.keys == ((110, 80),)
    _, motion = mp.load_motion(*mp.demo_paths())
    warped, tm = mp.warp_motion(motion, spec)
    assert isinstance(tm, mp.TimeMap) and warped.n_frames == tm.n_output
    with pytest.raises(mp.InputError, match="curve"):
        mp.warp_spec(keys=["110:80"], curve="wobbly")


@pytest.mark.render
def test_render_takes_a_file_or_a_dict_and_returns_what_it_made(tmp_path, variant):
    small = {
        "render": {"resolution": [64, 32], "spp": 1},
        "frames": {"stop": 2},
        "outputs": {"gif": False, "onion_skin": False, "contact_sheet": False},
    }
    result = mp.render({"name": "from_dict", **small}, out_dir=tmp_path, workers=1)
    assert isinstance(result, mp.RunResult) and result.out_dir == tmp_path / "from_dict"
    assert result.frames_rendered == 2 and result.manifest.is_file() and result.outputs
    assert all(p.is_file() for p in result.outputs)
    again = mp.render({"name": "from_dict", **small}, out_dir=tmp_path, workers=1)
    assert again.frames_rendered == 0 and again.frames_skipped == 2  # resumed, as the command line does
    cfg = tmp_path / "walk.yaml"
    cfg.write_text("render: {resolution: [64, 32], spp: 1}\nframes: {stop: 1}\noutputs: {gif: false}\n")
    assert mp.render(cfg, out_dir=tmp_path / "f", sets=["outputs.onion_skin=false"], workers=1).frames_total == 1
    with pytest.raises(mp.InputError, match="render.spp"):
        mp.render({"render": {"spp": 0}}, out_dir=tmp_path)
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(
        "name: s\nrender: {resolution: [64, 32], spp: 1}\nframes: {stop: 1}\n"
        "outputs: {gif: false, onion_skin: false}\nsweep: {render.seed: [1, 2]}\n"
    )
    with pytest.raises(mp.InputError, match="render_batch"):
        mp.render(sweep, out_dir=tmp_path)
    batch = mp.render_batch([sweep], out_dir=tmp_path / "b", workers=1)
    assert isinstance(batch, mp.BatchResult) and [c.status for c in batch.clips] == ["done", "done"]

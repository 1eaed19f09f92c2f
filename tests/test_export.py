"""The export command and its file layouts."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from asf_text import amc, chain_asf

from pipeline.cli import main
from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap import demo_paths, load_demo


@pytest.fixture()
def chain_files(tmp_path):
    asf_path = tmp_path / "chain.asf"
    amc_path = tmp_path / "chain.amc"
    asf_path.write_text(chain_asf(units="  length 0.45\n  angle deg", position="1 0 0"))
    amc_path.write_text(
        amc([(5, ["root 1 2 3 0 0 0", "a 0 0 90", "b 0 0"]), (6, ["root 0 0 0 0 0 0", "a 0 0 0", "b 0 0"])])
    )
    return asf_path, amc_path


def test_npz_layout_in_file_units(chain_files, tmp_path):
    out = tmp_path / "j.npz"
    assert main(["export", *map(str, chain_files), "-o", str(out)]) == 0
    d = np.load(out)
    assert list(d["bone_names"]) == ["root", "a", "b"]
    assert list(d["parents"]) == [-1, 0, 1]
    assert d["frame_ids"].tolist() == [5, 6]
    assert float(d["fps"]) == 120.0
    assert str(d["units"]).startswith("file")
    assert d["root"].dtype == np.float64 and d["root"].shape == (2, 3)
    # file units: root = position + translation = (1, 0, 0) + (1, 2, 3); a turned by rz 90 points -x
    np.testing.assert_allclose(d["root"][0], [2, 2, 3])
    np.testing.assert_allclose(d["a"][0], [1, 2, 3], atol=1e-12)
    np.testing.assert_allclose(d["b"][1], [1 + 2, 1, 0], atol=1e-12)


def test_metres_and_csv_agree(chain_files, tmp_path):
    npz, csv_path = tmp_path / "j.npz", tmp_path / "j.csv"
    assert main(["export", *map(str, chain_files), "-o", str(npz), "--units", "m"]) == 0
    assert main(["export", *map(str, chain_files), "-o", str(csv_path), "--units", "m"]) == 0
    rows = list(csv.reader(csv_path.open()))
    assert rows[0][:7] == ["frame", "root_x", "root_y", "root_z", "a_x", "a_y", "a_z"]
    assert [r[0] for r in rows[1:]] == ["5", "6"]
    table = np.array(rows[1:], dtype=float)[:, 1:].reshape(2, 3, 3)
    d = np.load(npz)
    np.testing.assert_allclose(table, np.stack([d["root"], d["a"], d["b"]], axis=1), rtol=1e-8)
    np.testing.assert_allclose(d["root"][0], np.array([2, 2, 3]) * 0.0254 / 0.45)


def test_demo_export_matches_python_api(tmp_path):
    out = tmp_path / "demo.npz"
    asf, amc_path = demo_paths()
    assert main(["export", str(asf), str(amc_path), "-o", str(out), "--units", "m", "--fps", "60"]) == 0
    skel, motion = load_demo()
    poses = forward_kinematics(motion)
    d = np.load(out)
    np.testing.assert_allclose(d["rwrist"], poses.end[:, skel.index["rwrist"]])
    assert float(d["fps"]) == 60.0


@pytest.mark.parametrize(
    "extra, message",
    [
        (["-o", "x.txt"], "expected a file ending in .npz or .csv"),
        (["-o", "x.npz", "--units", "cm"], "Invalid value for '--units'"),
        (["-o", "x.npz", "--fps", "0"], "Invalid value for '--fps'"),
    ],
)
def test_bad_arguments_exit_2(chain_files, tmp_path, capsys, extra, message, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["export", *map(str, chain_files), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not list(tmp_path.glob("x.*"))


def test_bad_motion_exits_2_with_one_line_and_writes_nothing(chain_files, tmp_path, capsys):
    asf_path, amc_path = chain_files
    amc_path.write_text(amc([(1, ["root 0 0 0 0 0 0", "a 0 0", "b 0 0"])]))
    out = tmp_path / "j.npz"
    assert main(["export", str(asf_path), str(amc_path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"error: {amc_path}:5: expected 3 values for bone 'a' (dof rx ry rz), got 2"
    assert "Traceback" not in err
    assert not out.exists() and not list(tmp_path.glob(".partial-*"))


def test_python_m_pipeline_runs(tmp_path):
    import subprocess
    import sys

    asf, amc_path = demo_paths()
    r = subprocess.run(
        [sys.executable, "-m", "pipeline", "export", str(asf), str(amc_path), "-o", str(tmp_path / "d.csv")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "d.csv").read_text().count("\n") == 301

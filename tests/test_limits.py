"""Inputs built to exhaust the machine, and inputs that once ended in a traceback: each is refused
at once with a message that names the file, the line or key, and the limit."""

from __future__ import annotations

import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pipeline import limits
from pipeline.cli import main
from pipeline.mocap.demo import demo_paths


def _validate(tmp_path: Path, text: str, capsys) -> tuple[int, str]:
    cfg = tmp_path / "bomb.yaml"
    cfg.write_text(text)
    status = main(["validate", str(cfg)])
    return status, capsys.readouterr().err


def _laughs(levels: int = 9) -> str:
    lines = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, levels):
        name, prev = chr(97 + i), chr(96 + i)
        lines.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 9) + "]")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    "text, message",
    [
        (_laughs(), "expands to more than 10000 values (YAML aliases?)"),
        ("render:" + " [" * 3000 + "]" * 3000 + "\n", "nests deeper than 64 levels"),
        ("a: " + "[" * (1 << 19) + "\n", "nests deeper than 64 levels"),
        ("".join(" " * i + f"k{i}:\n" for i in range(200)), "nests deeper than 64 levels"),
        ("check: {frames: [" + ",".join(["1"] * 300_000) + "]}\n", "has more than 20000 lines and list items"),
        ("warp: {frames: 1000000000}\n", "warp.frames: Input should be less than or equal to 1000000"),
        (
            "warp: {fps: 1e12}\n",
            "the warp makes 2.49e+12 output frames (speed 1, 120 -> 1e+12 fps); expected at most 1000000",
        ),
        ("warp: {speed: 1e-9}\n", "the warp makes 2.99e+11 output frames"),
        ('warp: {keys: ["100000000000000000000000:5"]}\n', "warp.keys[0]: expected frame numbers from 0 to 1000000"),
        ("frames: {stop: 100000000000000000000000}\n", "frames.stop: Input should be less than or equal to 1000000"),
        ("render: {resolution: [200000, 200000]}\n", "render.resolution: expected at most 16384 pixels either way"),
        (
            "render: {resolution: [8192, 8192], spp: 256}\n",
            "is 17179869184 samples a frame; expected at most 4294967295",
        ),
        ("render: {seed: 1e30}\n", "render.seed"),
        ("check: {frames: [0, 99999999999]}\n", "check.frames[1]: Input should be less than or equal to 1000000"),
        ("render: {spp: true}\n", "render.spp: expected a number, not true/false"),
        ("outputs: {joint_speed: {joint: lwristt}}\n", "outputs.joint_speed.joint: unknown bone 'lwristt'"),
        ("check: {frames: [0, 400]}\n", "check.frames[1]: check frame 400 is outside the output (frames 0..299)"),
    ],
)
def test_a_config_that_asks_too_much_is_refused_quickly_in_little_memory(tmp_path, capsys, text, message):
    t0, rss0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    status, err = _validate(tmp_path, text, capsys)
    assert status == 2 and message in err and "bomb.yaml" in err, err
    assert time.perf_counter() - t0 <= 10.0  # not a speed target (those are benchmarks): the bombs ran for minutes
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 <= 200 * 1024  # KB: 200 MB more at most


def test_a_config_over_1_mib_is_refused_before_it_is_read(tmp_path, capsys):
    status, err = _validate(tmp_path, "# " + "x" * limits.CONFIG_BYTES + "\n", capsys)
    assert status == 2 and f"expected at most {limits.CONFIG_BYTES} (1 MiB)" in err


def test_a_config_with_a_byte_order_mark_reads(tmp_path, capsys):
    status, err = _validate(tmp_path, "\ufeffrender: {spp: 2}\n", capsys)
    assert status == 0, err


def _amc(tmp_path: Path, data: bytes) -> Path:
    p = tmp_path / "m.amc"
    p.write_bytes(data)
    return p


def _export(tmp_path: Path, amc: Path, capsys) -> tuple[int, str]:
    asf, _ = demo_paths()
    status = main(["export", str(asf), str(amc), "-o", str(tmp_path / "out.csv")])
    return status, capsys.readouterr().err


DEMO_FRAME = b"1\nroot 0 0 0 0 0 0\n"


@pytest.mark.parametrize(
    "data, line, message",
    [
        (
            b":FULLY-SPECIFIED\n:DEGREES\n" + DEMO_FRAME.replace(b"0 0 0\n", b"0 0 \x00\n"),
            4,
            "a NUL byte: expected a text file",
        ),
        (b":DEGREES\n1\nroot 1e308 0 0 0 0 0\n", 3, "expected a value within ±1e+06, got '1e308'"),
        (
            "\ufeff:DEGREES\n1\nroot 0 0 0 0 0 0\n2\nroot 0 0 0 0 0 0\n".encode("utf-16"),
            1,
            "UTF-16 (or UTF-32) is not supported: convert the file to UTF-8",
        ),
    ],
)
def test_a_motion_file_that_is_not_motion_text_is_refused_with_its_line(tmp_path, capsys, data, line, message):
    status, err = _export(tmp_path, _amc(tmp_path, data), capsys)
    assert status == 2, err
    assert err.strip().startswith(f"error: {tmp_path / 'm.amc'}:{line}: {message}"), err
    assert "Traceback" not in err


def test_an_amc_with_a_utf8_byte_order_mark_reads(tmp_path, capsys):
    amc = _amc(tmp_path, b"\xef\xbb\xbf:FULLY-SPECIFIED\n:DEGREES\n" + DEMO_FRAME + DEMO_FRAME.replace(b"1\n", b"2\n"))
    status, err = _export(tmp_path, amc, capsys)
    assert status == 0, err


def test_a_10000_bone_chain_is_read_in_a_second():
    from pipeline.mocap.asf import parse_asf

    n = 10_000
    bones = "".join(
        f"begin\n id {i}\n name b{i}\n direction 0 1 0\n length 1\n axis 0 0 0 XYZ\nend\n" for i in range(1, n + 1)
    )
    hierarchy = "root b1\n" + "".join(f"b{i} b{i + 1}\n" for i in range(1, n))
    text = (
        ":version 1.10\n:name chain\n:units\n  length 1\n  angle deg\n:root\n order TX TY TZ RX RY RZ\n"
        " axis XYZ\n position 0 0 0\n orientation 0 0 0\n:bonedata\n"
        + bones
        + ":hierarchy\nbegin\n"
        + hierarchy
        + "end\n"
    )
    t0 = time.perf_counter()
    skel = parse_asf(text.encode(), "chain.asf")
    assert skel.n_bones == n + 1 and time.perf_counter() - t0 <= 10.0  # quadratic, 5000 bones took 527 s


def test_a_cycle_in_a_long_chain_is_named():
    from pipeline.errors import InputError
    from pipeline.mocap.asf import parse_asf

    bones = "".join(
        f"begin\n id {i}\n name b{i}\n direction 0 1 0\n length 1\n axis 0 0 0 XYZ\nend\n" for i in range(1, 5)
    )
    text = (
        ":root\n order TX TY TZ RX RY RZ\n axis XYZ\n position 0 0 0\n orientation 0 0 0\n:bonedata\n"
        + bones
        + ":hierarchy\nbegin\nroot b1\nb2 b3\nb3 b4\nb4 b2\nend\n"
    )
    with pytest.raises(InputError, match="cycle in :hierarchy: b.* -> b"):
        parse_asf(text.encode(), "cycle.asf")


RAISES = """
import sys
from pipeline.cli import app
from pipeline.config import sweep
def raises(*args, **kwargs):
    raise {exception}
sweep.expand = raises  # the commands import their stage when they run
sys.argv = ["mocap", "validate"]
app.run()
"""


def _validate_raising(tmp_path: Path, exception: str) -> subprocess.CompletedProcess:
    """``mocap validate`` in a child process where loading the config raises ``exception``."""
    return subprocess.run(
        [sys.executable, "-c", RAISES.format(exception=exception)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={"PATH": "/usr/bin:/bin", "TMPDIR": str(tmp_path)},
    )


def test_an_internal_error_is_one_line_exit_4_with_the_traceback_saved(tmp_path):
    r = _validate_raising(tmp_path, 'ZeroDivisionError("a bug")')
    assert r.returncode == 4, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert line.startswith("internal error: ZeroDivisionError: a bug (a bug; the traceback is in ")
    saved = Path(line.split("the traceback is in ")[1].split(";")[0])
    assert saved.parent == tmp_path and "ZeroDivisionError: a bug" in saved.read_text()


def _zeros_png(path: Path, w: int, h: int) -> Path:
    """A real, valid black PNG of ``w`` x ``h``: a few MB on disk, ``3 w h`` bytes decoded."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    z, row = zlib.compressobj(9), bytes(1 + 3 * w)  # filter byte 0, then black pixels
    idat = b"".join(z.compress(row) for _ in range(h)) + z.flush()
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b""))
    return path


def test_diff_refuses_a_decompression_bomb_from_its_header(tmp_path, capsys):
    from pipeline.outputs.images import write_png

    small = write_png(tmp_path / "small.png", np.zeros((16, 16, 3), np.uint8))
    bomb = _zeros_png(tmp_path / "bomb.png", 17000, 1000)  # 204 MB as the float image diff would decode
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    assert main(["diff", str(small), str(bomb)]) == 2
    assert "the image is 17000x1000; expected at most 16384 pixels either way" in capsys.readouterr().err
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 100 * 1024  # KB: nothing was decoded


def test_diff_of_grey_against_colour_is_bad_input_not_a_difference(tmp_path, capsys):
    from pipeline.outputs.images import write_png

    grey = write_png(tmp_path / "grey.png", np.zeros((16, 16, 1), np.uint8))
    colour = write_png(tmp_path / "colour.png", np.zeros((16, 16, 3), np.uint8))
    assert main(["diff", str(grey), str(colour)]) == 2
    assert "channel mismatch: reference has 1 channel(s), candidate 3" in capsys.readouterr().err


@pytest.mark.parametrize("new", ["right_upper_arm_humerus", "rhumerus_0123456", "rhumerus_012345"])
def test_bone_names_of_any_length_read_as_the_per_line_parser_reads_them(new):
    """The bulk parser compared names as 16-byte words and refused longer ones, which the ASF
    reader takes."""
    import re

    from pipeline.bench.baselines import parse_amc_per_line
    from pipeline.mocap.amc import parse_amc
    from pipeline.mocap.asf import parse_asf

    asf, amc = (p.read_text() for p in demo_paths())
    skel = parse_asf(re.sub(r"\brhumerus\b", new, asf).encode(), "long.asf")
    data = re.sub(r"^rhumerus ", f"{new} ", amc, flags=re.M).encode()
    bulk, slow = parse_amc(data, skel, "long.amc"), parse_amc_per_line(data, skel)
    np.testing.assert_array_equal(bulk.channels, slow.channels)
    assert new in skel.bone_names and bulk.channels.shape == (300, skel.n_channels)


def test_an_unknown_long_bone_name_is_named_in_full():
    from pipeline.errors import InputError
    from pipeline.mocap.amc import parse_amc
    from pipeline.mocap.asf import parse_asf

    asf, amc = (p.read_text() for p in demo_paths())
    data = amc.replace("\nrhumerus ", "\nright_upper_arm_humerus ", 1).encode()
    with pytest.raises(InputError, match="unknown bone 'right_upper_arm_humerus': not in the skeleton"):
        parse_amc(data, parse_asf(asf.encode(), "demo.asf"), "long.amc")


@pytest.mark.parametrize(
    "edit, message",
    [
        (
            (" direction 0 1 0\n", " direction 1e308 1 0\n"),
            "expected a number within ±1e+06 for direction, got '1e308'",
        ),
        (("length 1\n", "length inf\n"), "expected a number within ±1e+06 for length, got 'inf'"),
    ],
)
def test_an_asf_number_beyond_the_bound_is_refused_with_its_line(edit, message):
    """Found by the fuzz test: a direction of 1e308 has an infinite norm and became NaN."""
    from pipeline.errors import InputError
    from pipeline.mocap.asf import parse_asf

    text = (
        ":root\n order TX TY TZ RX RY RZ\n axis XYZ\n position 0 0 0\n orientation 0 0 0\n:bonedata\nbegin\n id 1\n"
        " name b1\n direction 0 1 0\n length 1\n axis 0 0 0 XYZ\nend\n:hierarchy\nbegin\nroot b1\nend\n"
    )
    with pytest.raises(InputError, match=re.escape(message)):
        parse_asf(text.replace(*edit).encode(), "odd.asf")


def test_a_control_byte_in_an_amc_is_refused_with_its_line(tmp_path, capsys):
    """Found by the fuzz test: the tokenizer took 0x01 for a space and numpy's parser did not,
    which ended in an internal assertion."""
    status, err = _export(tmp_path, _amc(tmp_path, b":DEGREES\n\x011\nroot 0 0 0 0 0 0\n"), capsys)
    assert status == 2 and "m.amc:2: a control byte 0x01: expected a text file" in err, err


def test_a_nul_in_a_config_is_refused_with_its_line(tmp_path, capsys):
    """Found by the fuzz test: ruamel.yaml's ReaderError is no MarkedYAMLError."""
    status, err = _validate(tmp_path, "render:\n  spp: 8\x00\n", capsys)
    assert status == 2 and "bomb.yaml:2: not valid YAML: character U+0000 is not allowed" in err, err


def test_a_dos_end_of_file_mark_is_not_an_error(tmp_path, capsys):
    amc = _amc(tmp_path, b":DEGREES\n1\nroot 0 0 0 0 0 0\n2\nroot 0 0 0 0 0 0\n\x1a")
    status, err = _export(tmp_path, amc, capsys)
    assert status == 0, err


def test_a_frame_number_beyond_the_bound_is_refused_not_wrapped(tmp_path, capsys):
    """10^23 became INT64_MIN once converted; now it is refused with its line."""
    status, err = _export(tmp_path, _amc(tmp_path, b":DEGREES\n100000000000000000000000\nroot 0 0 0 0 0 0\n"), capsys)
    assert status == 2 and "m.amc:2: expected a value within ±1e+06, got '100000000000000000000000'" in err, err


def test_running_out_of_memory_is_one_line_exit_4(tmp_path):
    r = _validate_raising(tmp_path, "MemoryError()")
    assert r.returncode == 4 and r.stderr.startswith("error: ran out of memory (the traceback is in ")
    assert len(r.stderr.strip().splitlines()) == 1

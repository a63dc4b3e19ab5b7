"""The `persp` console script installed with the package: help, `persp demo`, and its errors.

The PNG is checked with a minimal independent reader (zlib + the five PNG filters), not with the
encoder that wrote it.
"""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import sys
import zlib

import numpy as np
import pytest

LABEL_BAND = 32  # rows of title above the panels (the demo's layout)


def persp_exe() -> str:
    exe = shutil.which("persp", path=os.path.dirname(sys.executable))
    if exe is None:
        pytest.skip("the persp console script is not installed next to this Python")
    return exe


def run(*args, cwd=None):
    return subprocess.run([persp_exe(), *args], capture_output=True, text=True, timeout=120, cwd=cwd)


def read_png(path):
    """(width, height, pixels (H, W, 3) uint8) of an 8-bit RGB PNG, checking every chunk's CRC."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG signature"
    pos, chunks = 8, []
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])
        assert zlib.crc32(kind + body) == crc, f"bad CRC in {kind!r}"
        chunks.append((kind, body))
        pos += 12 + length
    assert chunks[0][0] == b"IHDR" and chunks[-1][0] == b"IEND"
    width, height, depth, color, _, _, interlace = struct.unpack(">IIBBBBB", chunks[0][1])
    assert (depth, color, interlace) == (8, 2, 0), "expected 8-bit RGB, not interlaced"
    raw = zlib.decompress(b"".join(body for kind, body in chunks if kind == b"IDAT"))
    stride = 3 * width
    assert len(raw) == height * (1 + stride)
    img = np.zeros((height, stride), np.int64)
    prev = np.zeros(stride, np.int64)
    for r in range(height):
        f = raw[r * (1 + stride)]
        line = np.frombuffer(raw, np.uint8, stride, r * (1 + stride) + 1).astype(np.int64)
        out = np.zeros(stride, np.int64)
        for i in range(stride):
            a = out[i - 3] if i >= 3 else 0
            b = prev[i]
            c = prev[i - 3] if i >= 3 else 0
            if f == 0:
                pred = 0
            elif f == 1:
                pred = a
            elif f == 2:
                pred = b
            elif f == 3:
                pred = (a + b) // 2
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            else:
                raise AssertionError(f"unknown filter {f}")
            out[i] = (line[i] + pred) & 0xFF
        img[r] = out
        prev = out
    return width, height, img.reshape(height, width, 3).astype(np.uint8)


def test_help_exits_zero():
    for args in (["--help"], ["demo", "--help"]):
        child = run(*args)
        assert child.returncode == 0, child.stderr
        assert "demo" in child.stdout and "Usage" in child.stdout
    assert "--size" in run("demo", "--help").stdout


def test_demo_writes_a_png_of_the_right_size_and_no_temp_file(tmp_path):
    out = tmp_path / "tmp.png"
    child = run("demo", "-o", str(out), "--size", "160x100", cwd=tmp_path)
    assert child.returncode == 0, child.stderr
    assert sorted(os.listdir(tmp_path)) == ["tmp.png"], "a temporary file was left behind"
    width, height, img = read_png(out)
    assert (width, height) == (2 * 160, 100 + LABEL_BAND)  # two panels side by side, a title band
    left, right = img[LABEL_BAND:, :160].astype(int), img[LABEL_BAND:, 160:].astype(int)
    # two different renderings of the same scene: mostly alike (sky), but not the same
    differ = np.any(left != right, axis=-1)
    assert 0.01 < differ.mean() < 0.9, differ.mean()
    # a checkerboard: both near-black and near-white pixels in each panel
    for panel in (left, right):
        gray = panel.mean(axis=-1)
        assert (gray < 60).any() and (gray > 200).any()
    # labelled: the title band is not uniform
    assert len(np.unique(img[:LABEL_BAND].reshape(-1, 3), axis=0)) > 1


def test_demo_overwrites_an_existing_file(tmp_path):
    out = tmp_path / "demo.png"
    out.write_bytes(b"old")
    child = run("demo", "-o", str(out), "--size", "40x30")
    assert child.returncode == 0, child.stderr
    assert read_png(out)[:2] == (80, 30 + LABEL_BAND)
    assert sorted(os.listdir(tmp_path)) == ["demo.png"]


@pytest.mark.parametrize("size", ["160by100", "160x", "x100", "abcxdef", "160x100x3", "1.5x2"])
def test_bad_size_is_one_clear_line(size, tmp_path):
    child = run("demo", "-o", str(tmp_path / "x.png"), "--size", size)
    assert child.returncode != 0
    lines = [line for line in child.stderr.splitlines() if line.strip() and not line.startswith("For more information")]
    assert len(lines) == 1, child.stderr
    assert "--size" in lines[0] and size in lines[0], lines[0]
    assert "panicked" not in child.stderr and "Traceback" not in child.stderr
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("size, word", [("0x100", "width"), ("100x0", "height"), ("99999x10", "width")])
def test_out_of_range_size_is_one_clear_line(size, word, tmp_path):
    child = run("demo", "-o", str(tmp_path / "x.png"), "--size", size)
    assert child.returncode != 0
    lines = [line for line in child.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, child.stderr
    assert word in lines[0] and size.split("x")[0 if word == "width" else 1] in lines[0], lines[0]
    assert os.listdir(tmp_path) == []


def test_unwritable_output_fails_cleanly_without_leftovers(tmp_path):
    target = tmp_path / "a_directory"
    target.mkdir()
    child = run("demo", "-o", str(target), "--size", "16x10")
    assert child.returncode != 0
    lines = [line for line in child.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "panicked" not in child.stderr, child.stderr
    assert sorted(os.listdir(tmp_path)) == ["a_directory"], "a temporary file was left behind"
    missing = run("demo", "-o", str(tmp_path / "no" / "such" / "dir.png"), "--size", "16x10")
    assert missing.returncode != 0 and "no" in missing.stderr
    assert sorted(os.listdir(tmp_path)) == ["a_directory"]

"""`persp compare`: runs end to end, writes one PNG of the documented layout, fails clearly."""

import struct

from persp._persp import cli_main


def png_size(path):
    data = open(path, "rb").read(24)
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    return struct.unpack(">II", data[16:24])


def test_compare_writes_the_figure(tmp_path, capfd):
    out = tmp_path / "compare.png"
    assert cli_main(["persp", "compare", "-o", str(out), "--size", "160x100", "--filter", "trilinear"]) == 0
    # Three panels of 160 x 100, a 120-pixel color bar column, 32 + 36 pixels of text bands.
    assert png_size(out) == (3 * 160 + 120, 32 + 100 + 36)
    printed = capfd.readouterr().out
    assert "affine uv error: max" in printed and "mean" in printed
    assert not list(tmp_path.glob(".*tmp*")), "no temporary file is left behind"


def _obj(path, vertices, uvs):
    lines = [f"v {x} {y} {z}" for x, y, z in vertices] + [f"vt {u} {v}" for u, v in uvs]
    lines += ["f 1/1 2/2 3/3", "f 1/1 3/3 4/4"]
    path.write_text("\n".join(lines) + "\n")
    return path


def _printed_max(capfd):
    out = capfd.readouterr().out
    return float(out.split("max ")[1].split(",")[0])


def test_compare_takes_a_mesh_file(tmp_path, capfd):
    uvs = [(0, 0), (1, 0), (1, 10), (0, 10)]
    # A strip receding from the camera: affine and perspective uv must differ.
    receding = _obj(tmp_path / "strip.obj", [(-1, 0, 0), (1, 0, 0), (1, 0, -20), (-1, 0, -20)], uvs)
    out = tmp_path / "strip.png"
    assert cli_main(["persp", "compare", str(receding), "-o", str(out), "--size", "160x100"]) == 0
    assert png_size(out) == (3 * 160 + 120, 32 + 100 + 36)
    assert _printed_max(capfd) > 0.1


def test_compare_rejects_bad_scenes_and_filters(tmp_path, capfd):
    out = tmp_path / "x.png"
    assert cli_main(["persp", "compare", str(tmp_path / "missing.obj"), "-o", str(out)]) == 1
    assert "missing.obj" in capfd.readouterr().err
    no_uv = tmp_path / "nouv.obj"
    no_uv.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert cli_main(["persp", "compare", str(no_uv), "-o", str(out)]) == 1
    assert "no texture coordinates" in capfd.readouterr().err
    assert cli_main(["persp", "compare", "--filter", "cubic", "-o", str(out)]) == 1
    assert "filter: expected" in capfd.readouterr().err
    assert not out.exists()

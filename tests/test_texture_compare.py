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


def test_compare_rejects_unknown_scenes_and_filters(tmp_path, capfd):
    out = tmp_path / "x.png"
    assert cli_main(["persp", "compare", "mesh.obj", "-o", str(out)]) == 1
    assert "only the built-in \"plane\"" in capfd.readouterr().err
    assert cli_main(["persp", "compare", "--filter", "cubic", "-o", str(out)]) == 1
    assert "filter: expected" in capfd.readouterr().err
    assert not out.exists()

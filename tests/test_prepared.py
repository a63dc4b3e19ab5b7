"""Prepared meshes: a ``persp.Mesh`` keeps its native, prepared form (converted arrays, mip
chains, face normals) across renders, and rebuilds it when an array or material is replaced.
The references are fresh meshes (nothing kept) and independent renders of the new arrays."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import meshgen
import persp
from persp.mesh import native


def textured_sphere() -> persp.Mesh:
    pos, nrm, uv, tri = meshgen.uv_sphere(12, 24)
    y, x = np.mgrid[0:64, 0:64]
    tex = np.where((((x // 8) + (y // 8)) % 2 == 1)[..., None], [240, 140, 40, 255], [40, 90, 200, 255]).astype(np.uint8)
    return persp.Mesh(pos, tri, nrm, 1 - uv, None, None, [persp.Material((1, 1, 1, 1), tex)])


def fresh(m: persp.Mesh) -> persp.Mesh:
    """The same arrays in a new Mesh (so nothing prepared is shared)."""
    mats = [persp.Material(mt.diffuse, None if mt.texture is None else mt.texture.copy(), mt.name) for mt in m.materials]
    return persp.Mesh(m.positions.copy(), m.triangles.copy(), m.normals, m.uvs, m.colors, m.material_ids, mats)


CAMERAS = [persp.Camera.look_at(eye=e) for e in [(0, 0, 3), (2, 1, 2), (-2, -1, 1.5)]]


@pytest.mark.parametrize("shade", persp.SHADES)
def test_prepared_renders_equal_fresh_ones(shade):
    mesh = textured_sphere()
    for cam in CAMERAS:  # the first render prepares, the later ones reuse
        got, g = persp.render(mesh, cam, (40, 56), shade, gbuffer=True)
        want, w = persp.render(fresh(mesh), cam, (40, 56), shade, gbuffer=True)
        assert got.tobytes() == want.tobytes()
        assert sorted(g) == sorted(w) and all(g[k].tobytes() == w[k].tobytes() for k in g)


def test_the_native_mesh_is_kept_until_a_part_is_replaced():
    mesh = textured_sphere()
    first = native(mesh)
    assert native(mesh) is first
    before = persp.render(mesh, CAMERAS[0], (32, 32), "albedo")
    # A new texture object: rebuilt, and the render shows the new texture (a flat red one).
    mesh.materials[0].texture = np.full((8, 8, 4), [255, 0, 0, 255], np.uint8)
    assert native(mesh) is not first
    red = persp.render(mesh, CAMERAS[0], (32, 32), "albedo", aa=False)  # covered pixels unblended
    covered = persp.render(mesh, CAMERAS[0], (32, 32), "triangle", gbuffer=True)[1]["tri_id"] >= 0
    assert not np.array_equal(before, red)
    assert np.allclose(red[covered], [1, 0, 0], atol=1e-6)
    # New positions: the render moves with them (a shifted mesh seen by a shifted camera).
    shifted = persp.Camera.look_at(eye=(5, 0, 3), target=(5, 0, 0), near=1, far=5)
    mesh.positions = mesh.positions + np.float32([5, 0, 0])
    again = persp.render(mesh, shifted, (32, 32), "albedo")
    assert np.array_equal(again, persp.render(fresh(mesh), shifted, (32, 32), "albedo"))
    # A new diffuse color and a new material list are seen too.
    mesh.materials[0].diffuse = (0.5, 0.5, 0.5, 1.0)
    assert np.array_equal(persp.render(mesh, shifted, (32, 32), "albedo"), persp.render(fresh(mesh), shifted, (32, 32), "albedo"))
    mesh.materials = [persp.Material((0, 1, 0, 1))]
    assert np.allclose(persp.render(mesh, shifted, (32, 32), "albedo", aa=False)[covered], [0, 1, 0], atol=1e-6)


def test_a_mesh_with_a_prepared_form_still_pickles():
    mesh = textured_sphere()
    persp.render(mesh, CAMERAS[0], (16, 16))
    back = pickle.loads(pickle.dumps(mesh))
    assert back._prepared is None and np.array_equal(back.positions, mesh.positions)
    assert np.array_equal(persp.render(back, CAMERAS[0], (16, 16)), persp.render(mesh, CAMERAS[0], (16, 16)))


def test_cli_orbit_matches_single_views(tmp_path):
    """`persp render --orbit` prepares once; each view equals the same camera rendered alone."""
    from persp._persp import cli_main

    path = meshgen.write_obj_sphere(tmp_path)
    assert cli_main(["persp", "render", str(path), "-o", str(tmp_path / "o.npz"), "--orbit", "3", "--size", "24x20"]) == 0
    mesh = persp.load_mesh(path)
    for k, cam in enumerate(persp.Camera.orbit(3, mesh, aspect=24 / 20)):
        got = np.load(tmp_path / f"o_{k:03d}.npz")["image"]
        assert np.array_equal(got, persp.render(fresh(mesh), cam, (20, 24)))

"""persp.Camera against float64 numpy versions of the OpenCV and OpenGL camera models."""

from __future__ import annotations

import numpy as np
import pytest

import persp


def rotation(axis, angle):
    axis = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def to_pixels(clip, h, w):
    """OpenCV pixel coordinates (u, v) of clip-space points under persp's pixel-center rule."""
    ndc = clip[:, :2] / clip[:, 3:4]
    return np.stack([(ndc[:, 0] + 1) * 0.5 * w - 0.5, (1 - ndc[:, 1]) * 0.5 * h - 0.5], 1)


def test_intrinsics_put_points_where_opencv_does():
    rng = np.random.default_rng(1)
    h, w = 480, 640
    fx, fy, cx, cy = 531.2, 527.9, 322.4, 236.8
    for _ in range(5):
        R = rotation(rng.normal(size=3), rng.uniform(0, np.pi))
        t = rng.normal(size=3)
        cam = persp.Camera.from_intrinsics(fx, fy, cx, cy, w, h, R=R, t=t)
        pc = np.column_stack([rng.uniform(-1, 1, 50), rng.uniform(-0.8, 0.8, 50), rng.uniform(1.0, 6.0, 50)])
        world = (pc - t) @ R  # R^T (pc - t)
        u = fx * pc[:, 0] / pc[:, 2] + cx
        v = fy * pc[:, 1] / pc[:, 2] + cy
        m = cam.clip_from_world(points=world)
        clip64 = np.column_stack([world, np.ones(len(world))]) @ m.T
        assert np.abs(to_pixels(clip64, h, w) - np.column_stack([u, v])).max() < 1e-4
        clip32 = cam.project(world.astype(np.float32), (h, w))
        assert np.abs(to_pixels(clip32.astype(np.float64), h, w) - np.column_stack([u, v])).max() < 1e-3
        assert np.allclose(clip32[:, 3], pc[:, 2], rtol=1e-5)  # w is OpenCV's depth


def test_extrinsics_forms_agree_and_bad_ones_are_refused():
    R, t = rotation([1, 2, 3], 0.7), np.array([0.1, -0.2, 3.0])
    a = persp.Camera.from_intrinsics(100, 100, 31.5, 23.5, 64, 48, R=R, t=t, near=0.1, far=10)
    b = persp.Camera.from_intrinsics(100, 100, 31.5, 23.5, 64, 48, extrinsics=np.hstack([R, t[:, None]]), near=0.1, far=10)
    assert np.array_equal(a.clip_from_world(), b.clip_from_world())
    assert np.allclose(a.eye, -R.T @ t)
    with pytest.raises(ValueError, match="extrinsics: expected a rigid"):
        persp.Camera.from_intrinsics(100, 100, 31.5, 23.5, 64, 48, R=2 * R)
    with pytest.raises(ValueError, match="fx: expected a positive focal length"):
        persp.Camera.from_intrinsics(-1, 100, 31.5, 23.5, 64, 48)
    with pytest.raises(ValueError, match="intrinsics are for 64 x 48 pixels"):
        a.project(np.zeros((1, 3), np.float32), (32, 32))


def test_look_at_matches_glu():
    eye, target, up = np.array([1.0, 2.0, 3.0]), np.array([0.0, 0.5, -1.0]), np.array([0.0, 1.0, 0.0])
    cam = persp.Camera.look_at(eye, target, up, fov=50, near=0.5, far=20)
    # gluLookAt + gluPerspective in float64.
    f = (target - eye) / np.linalg.norm(target - eye)
    s = np.cross(f, up); s /= np.linalg.norm(s)
    u = np.cross(s, f)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = s, u, -f
    view[:3, 3] = -view[:3, :3] @ eye
    aspect, n, fa = 2.0, 0.5, 20.0
    g = 1 / np.tan(np.radians(50) / 2)
    proj = np.array([[g / aspect, 0, 0, 0], [0, g, 0, 0], [0, 0, (fa + n) / (n - fa), 2 * fa * n / (n - fa)], [0, 0, -1, 0]])
    assert np.allclose(cam.view_matrix, view, atol=1e-12)
    assert np.allclose(cam.clip_from_world((100, 200)), proj @ view, atol=1e-12)
    assert np.allclose(cam.eye, eye) and np.allclose(cam.forward, f)
    # The repr reads as Python: numbers and None, not Rust's Some(...).
    assert repr(cam).endswith("near=0.5, far=20)"), repr(cam)
    assert repr(persp.Camera.look_at(eye)).endswith("near=None, far=None)")


def test_project_takes_meshes_and_fits_depth_planes():
    import trimesh  # noqa: F401  (the test environment has it; persp needs no glue for it)

    tm = pytest.importorskip("trimesh").creation.icosphere(subdivisions=2, radius=0.5)
    cam = persp.Camera.look_at((0, 0, 4))
    clip = cam.project(tm, (50, 100))
    ndc = clip[:, :3] / clip[:, 3:]
    assert clip.shape == (len(tm.vertices), 4)
    assert ndc[:, 2].min() > -1 and ndc[:, 2].max() < 1 and ndc[:, 2].min() < -0.9  # planes hug the sphere
    with pytest.raises(ValueError, match="aspect"):
        cam.project(tm)


def test_fit_frames_everything_and_orthographic_keeps_scale():
    pts = np.random.default_rng(0).normal(size=(200, 3)).astype(np.float32) * [3, 1, 0.5] + [10, 0, 0]
    for ortho in (False, True):
        cam = persp.Camera.fit(pts, aspect=1.5, ortho=ortho)
        ndc = cam.project(pts, (200, 300))
        ndc = ndc[:, :3] / ndc[:, 3:]
        assert np.abs(ndc).max() <= 1, ortho
    ortho = persp.Camera.orthographic(4.0, near=-10, far=10)
    c = ortho.project(np.array([[3.0, 2.0, 0.0]], np.float32), (10, 20))
    assert np.allclose(c[0], [0.75, 1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="up: "):
        persp.Camera.look_at((0, 1, 0), (0, 0, 0), (0, 1, 0))

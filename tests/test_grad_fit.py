"""End to end with numpy only: gradient descent through rasterize -> interpolate -> antialias and
their backward functions recovers a mesh's rotation from one target image to within 1 degree."""

from __future__ import annotations

import numpy as np

import persp
from meshgen import torus

SHAPE = (96, 96)


def hat(w):
    """The cross-product matrix of w: hat(w) @ x == np.cross(w, x)."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotation(w):
    """exp(hat(w)) by Rodrigues' formula."""
    angle = np.linalg.norm(w)
    if angle < 1e-15:
        return np.eye(3)
    k = hat(w / angle)
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def angle_between(a, b):
    """The angle, in degrees, of the rotation a^T b."""
    c = (np.trace(a.T @ b) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def clip_matrix():
    """A perspective camera 3 units down -z, 50 degree vertical field of view (OpenGL clip space)."""
    f = 1.0 / np.tan(np.radians(25.0))
    near, far = 0.5, 10.0
    proj = np.array([[f, 0, 0, 0], [0, f, 0, 0], [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)], [0, 0, -1, 0]])
    view = np.eye(4)
    view[2, 3] = -3.0
    return proj @ view


class Scene:
    def __init__(self):
        p, self.colors, self.tri = torus(24, 12)
        # The colours vary around the ring and turn with it, so the image shows every rotation.
        self.vertices = p.astype(np.float64)
        self.m = clip_matrix()

    def render(self, r):
        world = self.vertices @ r.T
        pos = (np.c_[world, np.ones(len(world))] @ self.m.T).astype(np.float32)
        frags = persp.rasterize(pos, self.tri, SHAPE)
        color = persp.interpolate(self.colors, frags, self.tri)
        return world, pos, frags, color, persp.antialias(color, frags, pos, self.tri)

    def loss_and_torque(self, r, target):
        """The image loss and its gradient with respect to an infinitesimal rotation w of the
        world positions (R <- exp(hat(w)) R): d loss / d w = sum_i x_i x g_i."""
        world, pos, frags, color, image = self.render(r)
        grad_image = 2.0 * (image - target)
        grad_color, grad_pos_aa = persp.antialias_backward(grad_image, color, frags, pos, self.tri)
        grads = persp.interpolate_backward(grad_color, frags, self.colors, self.tri)
        grad_pos = persp.rasterize_backward(frags, pos, self.tri, grad_bary=grads.grad_bary) + grad_pos_aa
        grad_world = grad_pos.astype(np.float64) @ self.m[:, :3]
        return float(((image - target) ** 2).sum()), np.cross(world, grad_world).sum(0)


def test_gradient_descent_recovers_a_rotation_within_one_degree():
    scene = Scene()
    truth = rotation(np.array([0.6, -0.3, 0.2]))
    target = scene.render(truth)[4]
    r = rotation(np.radians(12.0) * np.array([0.48, 0.6, -0.64])) @ truth
    start = angle_between(r, truth)
    first_loss = None
    # Adam on the rotation's tangent space (numpy only).
    m, v = np.zeros(3), np.zeros(3)
    for step in range(1, 121):
        loss, g = scene.loss_and_torque(r, target)
        first_loss = loss if first_loss is None else first_loss
        m = 0.9 * m + 0.1 * g
        v = 0.999 * v + 0.001 * g * g
        lr = 0.02 * 0.98**step
        r = rotation(-lr * (m / (1 - 0.9**step)) / (np.sqrt(v / (1 - 0.999**step)) + 1e-12)) @ r
    final = angle_between(r, truth)
    print(f"rotation fit: {start:.2f} -> {final:.3f} degrees, loss {first_loss:.3g} -> {loss:.3g}")
    assert start > 11.9 and final < 1.0, (start, final)

//! The built-in default scene: a checkerboard ground plane receding to the horizon (two huge
//! triangles, the case where affine interpolation fails most visibly, and crossing the near
//! plane) and a few shaded objects.

use glam::{Mat4, Vec3};

/// Per-vertex attribute channels: world position (3), normal (3), albedo (3), checker flag (1).
pub const CHANNELS: usize = 10;

/// Geometry in clip space plus its per-vertex attributes.
pub struct Scene {
    pub clip: Vec<[f32; 4]>,
    pub tri: Vec<[u32; 3]>,
    /// `clip.len() * CHANNELS` values.
    pub attr: Vec<f32>,
}

#[derive(Default)]
struct Builder {
    world: Vec<Vec3>,
    attr: Vec<f32>,
    tri: Vec<[u32; 3]>,
}

impl Builder {
    fn vertex(&mut self, p: Vec3, n: Vec3, albedo: Vec3, checker: bool) -> u32 {
        self.world.push(p);
        self.attr.extend_from_slice(&[p.x, p.y, p.z, n.x, n.y, n.z, albedo.x, albedo.y, albedo.z]);
        self.attr.push(if checker { 1.0 } else { 0.0 });
        (self.world.len() - 1) as u32
    }

    /// A quad as two triangles, counter-clockwise seen from outside.
    fn quad(&mut self, corners: [Vec3; 4], albedo: Vec3, checker: bool) {
        let n = (corners[1] - corners[0]).cross(corners[2] - corners[0]).normalize();
        let v = corners.map(|p| self.vertex(p, n, albedo, checker));
        self.tri.push([v[0], v[1], v[2]]);
        self.tri.push([v[0], v[2], v[3]]);
    }

    fn sphere(&mut self, center: Vec3, radius: f32, albedo: Vec3) {
        let (rings, segments) = (24u32, 48u32);
        let first = self.world.len() as u32;
        for i in 0..=rings {
            let theta = std::f32::consts::PI * i as f32 / rings as f32;
            for j in 0..=segments {
                let phi = std::f32::consts::TAU * j as f32 / segments as f32;
                let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
                self.vertex(center + radius * n, n, albedo, false);
            }
        }
        let stride = segments + 1;
        for i in 0..rings {
            for j in 0..segments {
                let a = first + i * stride + j;
                let (b, c, d) = (a + stride, a + stride + 1, a + 1);
                self.tri.push([a, b, c]);
                self.tri.push([a, c, d]);
            }
        }
    }

    fn cube(&mut self, center: Vec3, half: f32, yaw: f32, albedo: Vec3) {
        let rot = Mat4::from_rotation_y(yaw);
        let p = |x: f32, y: f32, z: f32| center + rot.transform_vector3(Vec3::new(x, y, z) * half);
        let faces = [
            [p(-1., -1., 1.), p(1., -1., 1.), p(1., 1., 1.), p(-1., 1., 1.)],
            [p(1., -1., -1.), p(-1., -1., -1.), p(-1., 1., -1.), p(1., 1., -1.)],
            [p(1., -1., 1.), p(1., -1., -1.), p(1., 1., -1.), p(1., 1., 1.)],
            [p(-1., -1., -1.), p(-1., -1., 1.), p(-1., 1., 1.), p(-1., 1., -1.)],
            [p(-1., 1., 1.), p(1., 1., 1.), p(1., 1., -1.), p(-1., 1., -1.)],
        ];
        for face in faces {
            self.quad(face, albedo, false);
        }
    }
}

/// The demo scene seen by a camera at eye height looking down the -z axis, for one aspect ratio.
pub fn build(aspect: f32) -> Scene {
    let mut b = Builder::default();
    let (near_z, far_z, half_x) = (0.5, -60.0, 16.0);
    b.quad(
        [Vec3::new(-half_x, 0.0, near_z), Vec3::new(half_x, 0.0, near_z), Vec3::new(half_x, 0.0, far_z), Vec3::new(-half_x, 0.0, far_z)],
        Vec3::ONE,
        true,
    );
    b.sphere(Vec3::new(-1.6, 0.8, -6.0), 0.8, Vec3::new(0.85, 0.3, 0.25));
    b.cube(Vec3::new(1.7, 0.6, -5.0), 0.6, 0.6, Vec3::new(0.25, 0.5, 0.85));
    b.sphere(Vec3::new(0.6, 1.2, -14.0), 1.2, Vec3::new(0.3, 0.75, 0.35));
    let view = glam::camera::rh::view::look_at_mat4(Vec3::new(0.0, 1.5, 1.0), Vec3::new(0.0, 0.9, -8.0), Vec3::Y);
    let proj = glam::camera::rh::proj::opengl::perspective(55f32.to_radians(), aspect, 0.1, 500.0);
    let view_proj = proj * view;
    let clip = b.world.iter().map(|&p| (view_proj * p.extend(1.0)).to_array()).collect();
    Scene { clip, tri: b.tri, attr: b.attr }
}

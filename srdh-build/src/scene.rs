//! Scenes: triangles, a camera and lights, as `scene.toml` describes them
//! (`FORMATS.md` in the shared data fixes the format).

use srdh_core::Triangle;

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub eye: [f32; 3],
    /// Point the camera looks at.
    pub target: [f32; 3],
    /// Up hint.
    pub up: [f32; 3],
    /// Vertical (and, the image being square, horizontal) field of view, degrees.
    pub fov_y_deg: f32,
}

/// A light that shadow rays are aimed at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// A point light.
    Point {
        /// Its position.
        position: [f32; 3],
    },
    /// A parallelogram area light: points `corner + a·edge_u + b·edge_v`, `a, b ∈ [0, 1]`.
    Quad {
        /// One corner.
        corner: [f32; 3],
        /// First edge from the corner.
        edge_u: [f32; 3],
        /// Second edge from the corner.
        edge_v: [f32; 3],
    },
}

/// A scene ready to bake and render: all mesh objects merged into one
/// triangle list (in file order), the camera and the lights.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Triangles in the order of the source mesh.
    pub triangles: Vec<Triangle>,
    /// The camera shadow rays are generated from.
    pub camera: Camera,
    /// One or more lights, in file order.
    pub lights: Vec<Light>,
}

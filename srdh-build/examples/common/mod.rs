//! Geometry the examples build their scenes from, with glam: boxes and
//! parallelograms as triangles, in a winding order with outward normals.

use srdh_build::Triangle;
use srdh_core::glam::{vec3, Vec3};

/// The parallelogram `corner + a·edge_u + b·edge_v`, `a, b ∈ [0, 1]`, as two
/// triangles; its front faces `edge_u × edge_v`. Texture coordinates
/// `(a, b)` of each triangle's corners are [`QUAD_UV`].
pub fn quad(corner: Vec3, edge_u: Vec3, edge_v: Vec3) -> [Triangle; 2] {
    let [c00, c10, c11, c01] = [corner, corner + edge_u, corner + edge_u + edge_v, corner + edge_v];
    [Triangle::from_vec3(c00, c10, c11), [c00, c11, c01].into()]
}

/// The `(a, b)` of the corners of [`quad`]'s two triangles, in order.
// Only the examples that texture their quads use it.
#[allow(dead_code)]
pub const QUAD_UV: [[[f32; 2]; 3]; 2] = [
    [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]],
    [[0.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
];

/// The axis-aligned box from `min` to `max` as 12 triangles.
pub fn cuboid(min: Vec3, max: Vec3) -> Vec<Triangle> {
    let size = max - min;
    let (x, y, z) = (
        vec3(size.x, 0.0, 0.0),
        vec3(0.0, size.y, 0.0),
        vec3(0.0, 0.0, size.z),
    );
    [
        quad(min, y, x),
        quad(min, z, y),
        quad(min, x, z),
        quad(max, -x, -y),
        quad(max, -y, -z),
        quad(max, -z, -x),
    ]
    .concat()
}

//! A primitive's triangles: its positions and indices read, lists, strips
//! and fans turned into triangles, in the mesh's own space.

use super::buffers::{le4, unsigned, Buffers, Element};
use super::PrimitiveProblem;
use crate::scene::SceneError;
use srdh_core::Triangle;
use std::path::Path;

/// A primitive's triangles, in the mesh's own space.
pub(super) fn primitive_triangles(
    primitive: &::gltf::Primitive<'_>,
    buffers: &mut Buffers<'_>,
    path: &Path,
    problem: &dyn Fn(PrimitiveProblem) -> SceneError,
) -> Result<Vec<Triangle>, SceneError> {
    use ::gltf::mesh::Mode;
    let mode = match primitive.mode() {
        Mode::Triangles => Mode::Triangles,
        Mode::TriangleStrip => Mode::TriangleStrip,
        Mode::TriangleFan => Mode::TriangleFan,
        other => {
            let mode = match other {
                Mode::Points => "POINTS",
                Mode::Lines => "LINES",
                Mode::LineLoop => "LINE_LOOP",
                _ => "LINE_STRIP",
            };
            return Err(problem(PrimitiveProblem::NotTriangles { mode }));
        }
    };
    let positions = primitive
        .get(&::gltf::Semantic::Positions)
        .ok_or_else(|| problem(PrimitiveProblem::NoPositions))?;
    let positions = buffers.read(&positions, Element::Position, path, problem, |b| {
        [0, 4, 8].map(|o| f32::from_le_bytes(le4(&b[o..])))
    })?;
    let corners: Vec<u32> = match primitive.indices() {
        Some(indices) => buffers.read(&indices, Element::Index, path, problem, unsigned)?,
        // Non-indexed vertices are numbered in order; more than u32 can
        // number would not fit a blob anyway.
        None => (0..u32::try_from(positions.len()).unwrap_or(u32::MAX)).collect(),
    };
    let n = corners.len();
    let triples: Vec<[u32; 3]> = match mode {
        Mode::Triangles => {
            if n % 3 != 0 {
                return Err(problem(PrimitiveProblem::PartialTriangle { count: n }));
            }
            corners.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
        }
        // Triangle i of a strip is (i, i+1, i+2), its odd ones' last two
        // swapped to keep the winding; of a fan (i+1, i+2, 0).
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .map(|i| {
                let (a, b, c) = (corners[i], corners[i + 1], corners[i + 2]);
                if i % 2 == 0 {
                    [a, b, c]
                } else {
                    [a, c, b]
                }
            })
            .collect(),
        _ => (0..n.saturating_sub(2))
            .map(|i| [corners[i + 1], corners[i + 2], corners[0]])
            .collect(),
    };
    crate::input::indexed_triangles(&positions, &triples).map_err(|e| {
        problem(PrimitiveProblem::IndexOutOfRange {
            triangle: e.triangle,
            index: e.index,
            vertices: e.positions,
        })
    })
}

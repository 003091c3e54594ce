//! The node walk: the scene's nodes depth first, each node's transform
//! composed with its parents', each mesh instance's primitives placed in
//! world space.

use super::buffers::Buffers;
use super::primitive::primitive_triangles;
use super::{GltfError, PrimitiveAt, MAX_LOADED_TRIANGLES};
use crate::scene::{check_triangle, SceneError};
use glam::{DMat4, DQuat, DVec3};
use srdh_core::Triangle;
use std::path::Path;

/// The triangles the document's scene places, in world space.
pub(super) fn scene_triangles(
    document: &::gltf::Document,
    buffers: &mut Buffers<'_>,
    path: &Path,
) -> Result<Vec<Triangle>, SceneError> {
    let error = |source| SceneError::Gltf {
        path: path.to_owned(),
        source,
    };
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or(GltfError::NoScene)
        .map_err(error)?;
    let mut triangles = Vec::new();
    let mut placed = vec![false; document.nodes().len()];
    // Depth first, each node before its children, children in order: an
    // explicit stack, so a deep hierarchy cannot overflow the call stack.
    let mut stack: Vec<(::gltf::Node<'_>, DMat4)> = scene.nodes().map(|n| (n, DMat4::IDENTITY)).collect();
    stack.reverse();
    while let Some((node, parent)) = stack.pop() {
        let seen = placed.get_mut(node.index()).map(|p| std::mem::replace(p, true));
        if seen != Some(false) {
            return Err(error(GltfError::NodeRepeated {
                scene: scene.index(),
                node: node.index(),
            }));
        }
        let world = parent * local_transform(&node).map_err(error)?;
        if let Some(mesh) = node.mesh() {
            for primitive in mesh.primitives() {
                let at = PrimitiveAt {
                    node: node.index(),
                    mesh: mesh.index(),
                    mesh_name: mesh.name().map(str::to_owned),
                    primitive: primitive.index(),
                };
                let problem = |problem| {
                    error(GltfError::Primitive {
                        at: at.clone(),
                        problem,
                    })
                };
                let corners = primitive_triangles(&primitive, buffers, path, &problem)?;
                if corners.len() > MAX_LOADED_TRIANGLES - triangles.len() {
                    return Err(error(GltfError::TooManyTriangles {
                        limit: MAX_LOADED_TRIANGLES,
                    }));
                }
                triangles.reserve(corners.len());
                for local in corners {
                    let v = local.v.map(|p| {
                        world
                            .transform_point3(DVec3::from(p.map(f64::from)))
                            .as_vec3()
                            .to_array()
                    });
                    let triangle = Triangle::new(v[0], v[1], v[2]);
                    check_triangle(path, triangles.len(), &triangle)?;
                    triangles.push(triangle);
                }
            }
        }
        let children: Vec<_> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|child| (child, world)));
    }
    Ok(triangles)
}

/// A node's own transform: its matrix, or its translation, rotation and
/// scale, in f64.
fn local_transform(node: &::gltf::Node<'_>) -> Result<DMat4, GltfError> {
    match node.transform() {
        ::gltf::scene::Transform::Matrix { matrix } => {
            Ok(DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from))))
        }
        ::gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => {
            // glTF requires a unit quaternion; writers round, so normalise.
            let q = DQuat::from_array(rotation.map(f64::from));
            let length = q.length();
            if !length.is_finite() || length == 0.0 {
                return Err(GltfError::Node {
                    node: node.index(),
                    reason: format!("its rotation {rotation:?} is not a unit quaternion"),
                });
            }
            Ok(DMat4::from_scale_rotation_translation(
                DVec3::from(scale.map(f64::from)),
                q.normalize(),
                DVec3::from(translation.map(f64::from)),
            ))
        }
    }
}

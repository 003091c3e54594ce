//! The `gltf` target: hostile `.gltf` and `.glb` bytes.

use srdh_build::gltf::parse_gltf;
use srdh_build::scene::{SceneError, MAX_COORDINATE};

/// Input: the bytes of a glTF file, JSON or GLB (told apart by the GLB
/// magic), read with no directory, so only the GLB's binary chunk and data
/// URIs can supply buffers.
///
/// `parse_gltf` must return an error (whose message formats) or at least
/// one triangle, each finite and within ±`MAX_COORDINATE`.
pub fn gltf(data: &[u8]) {
    match parse_gltf(data, None, "fuzz.glb") {
        Ok(triangles) => {
            assert!(!triangles.is_empty());
            for t in &triangles {
                assert!(
                    t.v.iter()
                        .flatten()
                        .all(|x| x.is_finite() && x.abs() <= MAX_COORDINATE),
                    "{t:?}"
                );
            }
        }
        Err(e) => {
            assert!(
                !matches!(e, SceneError::MeshRead { .. }),
                "bytes cannot fail to be read: {e}"
            );
            drop(e.to_string());
        }
    }
}

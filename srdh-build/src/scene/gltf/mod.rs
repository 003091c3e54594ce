//! glTF 2.0 meshes: a `.gltf` (JSON, with its buffers in other files or in
//! data URIs) or a `.glb` (one binary file), read with the `gltf` crate.
//!
//! The triangles are those the scene places, in world space: the default
//! scene (the first scene when the file names none), its nodes depth first
//! in their order, each node's matrix or translation–rotation–scale
//! composed with its parents' (in f64), and each mesh instance's primitives
//! in order. Triangle lists, strips and fans are read, indexed or not
//! (strips and fans as the triangles the glTF specification makes of them);
//! points and lines are refused, naming the mesh and primitive. Skins and
//! morph targets are not applied (the rest positions are used), and
//! materials, textures, cameras and lights play no part.
//!
//! External buffers resolve against the file's directory (their URIs
//! percent-decoded); `data:` URIs with base64 content are decoded; other
//! URI schemes are refused. A required extension is refused unless it
//! concerns only appearance (`KHR_materials_*`, `KHR_texture_*`,
//! `EXT_texture_*`, `MSFT_texture_*`, `KHR_lights_punctual`): compression
//! and quantisation would change what the positions mean. Extensions that
//! are used but not required are ignored, as the specification lets a
//! reader do (so `EXT_mesh_gpu_instancing` gives each node its mesh once).
//!
//! Every accessor read is bounds-checked here rather than by the crate's
//! reader, so that no file can make the loader panic.
//!
//! The loader and its errors are here; the document check, the node walk,
//! a primitive's triangles, the bounds-checked buffer reads and the GLB
//! writer ([`glb_bytes`]) are submodules.

mod buffers;
mod document;
mod glb;
mod primitive;
#[cfg(test)]
mod tests;
mod walk;

pub use glb::glb_bytes;

use crate::scene::SceneError;
use buffers::Buffers;
use document::parse_document;
use srdh_core::Triangle;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};
use walk::scene_triangles;

/// Where in a glTF scene a primitive is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PrimitiveAt {
    /// The node that places the mesh.
    pub node: usize,
    /// The mesh's index in the file.
    pub mesh: usize,
    /// The mesh's name, if it has one.
    pub mesh_name: Option<String>,
    /// The primitive's index in the mesh.
    pub primitive: usize,
}

impl fmt::Display for PrimitiveAt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "mesh {}", self.mesh)?;
        if let Some(name) = &self.mesh_name {
            write!(f, " ({name:?})")?;
        }
        write!(f, ", primitive {} (placed by node {})", self.primitive, self.node)
    }
}

/// Why a glTF file cannot be loaded: what is wrong, and where in the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GltfError {
    /// Not a glTF 2.0 file: the JSON, the GLB container, or the schema and
    /// its references are broken (the `gltf` crate's message).
    #[error("not a valid glTF 2.0 file: {message}")]
    Parse {
        /// What is wrong.
        message: String,
    },
    /// The file requires an extension that changes what its geometry means.
    #[error("requires the extension {name}, which srdh does not read")]
    RequiredExtension {
        /// The extension's name.
        name: String,
    },
    /// The file has no scene, so nothing places its meshes.
    #[error("has no scene, so no node places a mesh")]
    NoScene,
    /// A node is reached twice from the scene's roots: the node hierarchy
    /// has a cycle, or a node has two parents.
    #[error("node {node} appears twice under scene {scene} (a cycle, or a node with two parents)")]
    NodeRepeated {
        /// The scene.
        scene: usize,
        /// The node.
        node: usize,
    },
    /// A node's transform is not one.
    #[error("node {node}: {reason}")]
    Node {
        /// The node.
        node: usize,
        /// What is wrong.
        reason: String,
    },
    /// A buffer's data cannot be had: an unsupported or malformed URI, a
    /// missing binary chunk, or fewer bytes than its `byteLength`.
    #[error("buffer {buffer}: {reason}")]
    Buffer {
        /// The buffer.
        buffer: usize,
        /// What is wrong.
        reason: String,
    },
    /// A buffer's external file cannot be read.
    #[error("buffer {buffer}: cannot read {}: {source}", path.display())]
    BufferRead {
        /// The buffer.
        buffer: usize,
        /// The file its URI names.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// A primitive of a mesh the scene places cannot be made into triangles.
    #[error("{at}: {problem}")]
    Primitive {
        /// Which primitive, of which mesh, placed by which node.
        at: PrimitiveAt,
        /// What is wrong.
        problem: PrimitiveProblem,
    },
    /// The scene places more triangles than any blob can hold.
    #[error("the scene places more than {limit} triangles, more than a blob holds")]
    TooManyTriangles {
        /// [`MAX_LOADED_TRIANGLES`].
        limit: usize,
    },
}

/// What is wrong with one primitive.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum PrimitiveProblem {
    /// Points or lines: not surfaces, so nothing a shadow ray can hit.
    #[error("its mode is {mode}, not triangles: srdh bakes triangle lists, strips and fans")]
    NotTriangles {
        /// The mode, as glTF names it (`POINTS`, `LINES`, …).
        mode: &'static str,
    },
    /// The primitive has no `POSITION` attribute (the crate's validation
    /// refuses such a file first).
    #[error("it has no POSITION attribute")]
    NoPositions,
    /// An accessor the primitive reads cannot be read as it must be.
    #[error("accessor {accessor} ({role}): {reason}")]
    Accessor {
        /// The accessor.
        accessor: usize,
        /// What the primitive reads it for: `POSITION` or `indices`.
        role: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A triangle list whose vertex count is not a multiple of three.
    #[error("its {count} vertices do not make whole triangles (a triangle list needs a multiple of 3)")]
    PartialTriangle {
        /// Vertices (indices, for an indexed primitive).
        count: usize,
    },
    /// An index past the last vertex.
    #[error("triangle {triangle} refers to vertex {index}, and the primitive has {vertices}")]
    IndexOutOfRange {
        /// The triangle, counting from 0 in the primitive.
        triangle: usize,
        /// The index.
        index: u32,
        /// The primitive's vertex count.
        vertices: usize,
    },
}

/// The most triangles a glTF scene may place: more than any blob can hold,
/// as every triangle takes [`size_of::<Triangle>`](std::mem::size_of) bytes
/// of a payload of at most [`srdh_core::blob::MAX_PAYLOAD_LEN`]. Instancing
/// lets a small file place far more; the limit stops such a file before it
/// exhausts memory.
pub const MAX_LOADED_TRIANGLES: usize =
    srdh_core::blob::MAX_PAYLOAD_LEN as usize / std::mem::size_of::<Triangle>();

/// Load a `.gltf` or `.glb` file's triangles (see the [module](self) docs);
/// external buffers resolve against the file's directory.
///
/// # Errors
/// [`SceneError::MeshRead`] when the file cannot be read, and everything
/// [`parse_gltf`] reports.
pub fn load_gltf(path: impl AsRef<Path>) -> Result<Vec<Triangle>, SceneError> {
    let path = path.as_ref();
    let read_err = |source| SceneError::MeshRead {
        path: path.to_owned(),
        source,
    };
    crate::input::check_regular_file(path).map_err(read_err)?;
    let bytes = std::fs::read(path).map_err(read_err)?;
    parse_gltf(&bytes, path.parent(), path)
}

/// The triangles of a glTF file's bytes (JSON or GLB, told apart by the GLB
/// magic). External buffers resolve against `base_dir`; with `None` only
/// the GLB's binary chunk and data URIs can be read. `path` names the file
/// in errors.
///
/// # Errors
/// [`SceneError::Gltf`] with a [`GltfError`] saying what and where,
/// [`SceneError::EmptyMesh`] when the scene places no triangle, and the
/// vertex checks of [`check_triangle`](crate::scene::check_triangle).
pub fn parse_gltf(
    bytes: &[u8],
    base_dir: Option<&Path>,
    path: impl AsRef<Path>,
) -> Result<Vec<Triangle>, SceneError> {
    let path = path.as_ref();
    let error = |source| SceneError::Gltf {
        path: path.to_owned(),
        source,
    };
    let ::gltf::Gltf { document, blob } = parse_document(bytes).map_err(error)?;
    let mut buffers = Buffers {
        base_dir,
        blob,
        data: vec![None; document.buffers().len()],
    };
    let triangles = scene_triangles(&document, &mut buffers, path)?;
    if triangles.is_empty() {
        return Err(SceneError::EmptyMesh {
            path: path.to_owned(),
        });
    }
    Ok(triangles)
}

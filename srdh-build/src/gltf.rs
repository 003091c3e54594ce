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

use crate::scene::{check_triangle, SceneError};
use base64::Engine as _;
use glam::{DMat4, DQuat, DVec3};
use srdh_core::Triangle;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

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

/// Required extensions that change only how a surface looks, never where it
/// is: a file that requires one still loads.
const APPEARANCE_EXTENSIONS: [&str; 4] = ["KHR_materials_", "KHR_texture_", "EXT_texture_", "MSFT_texture_"];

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
/// vertex checks of [`check_triangle`].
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

/// The bytes of a GLB file holding `json` (the glTF JSON) and `bin` (the
/// binary chunk, which a buffer without a `uri` refers to; none if empty),
/// laid out as the glTF 2.0 specification fixes: a 12-byte header, then
/// each chunk with its 8-byte header, padded to four bytes (the JSON with
/// spaces, the binary chunk with zeros). For tools and tests that write a
/// scene; `None` when the file would exceed the format's 4 GiB.
#[must_use]
pub fn glb_bytes(json: &str, bin: &[u8]) -> Option<Vec<u8>> {
    let padded = |len: usize| len.checked_add(3).map(|n| n & !3);
    let json_len = padded(json.len())?;
    let bin_len = padded(bin.len())?;
    let total = 12 + 8 + json_len + if bin.is_empty() { 0 } else { 8 + bin_len };
    let total32 = u32::try_from(total).ok()?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(json_len as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json.as_bytes());
    out.resize(20 + json_len, b' ');
    if !bin.is_empty() {
        out.extend_from_slice(&(bin_len as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(bin);
        out.resize(total, 0);
    }
    Some(out)
}

/// Parse and validate the document; refuse the required extensions srdh
/// does not read.
fn parse_document(bytes: &[u8]) -> Result<::gltf::Gltf, GltfError> {
    let parse = |e: ::gltf::Error| GltfError::Parse {
        message: e.to_string(),
    };
    // The crate subtracts the 12-byte header from the length the header
    // gives without checking it first.
    if bytes.starts_with(b"glTF") {
        let Some(length) = bytes.get(8..12).and_then(|b| <[u8; 4]>::try_from(b).ok()) else {
            return Err(GltfError::Parse {
                message: format!("a GLB header is 12 bytes, and the file has {}", bytes.len()),
            });
        };
        let length = u32::from_le_bytes(length);
        if length < 12 {
            return Err(GltfError::Parse {
                message: format!("the GLB header gives a length of {length} bytes, less than its own 12"),
            });
        }
    }
    let ::gltf::Gltf { document, blob } =
        ::gltf::Gltf::from_slice_without_validation(bytes).map_err(parse)?;
    let mut json = document.into_json();
    if let Some(name) = json
        .extensions_required
        .iter()
        .find(|name| !appearance_only(name))
    {
        return Err(GltfError::RequiredExtension { name: name.clone() });
    }
    // The crate's validation refuses every required extension it was not
    // built to parse; those left only change how surfaces look.
    json.extensions_required.clear();
    // Its validation looks up each POSITION accessor before it has checked
    // that the accessor exists.
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            if let Some(index) = primitive
                .attributes
                .values()
                .find(|i| i.value() >= json.accessors.len())
            {
                return Err(GltfError::Parse {
                    message: format!(
                        "meshes[{m}].primitives[{p}].attributes: accessor {} does not exist ({} accessors)",
                        index.value(),
                        json.accessors.len()
                    ),
                });
            }
        }
    }
    let document = ::gltf::Document::from_json(json).map_err(parse)?;
    Ok(::gltf::Gltf { document, blob })
}

fn appearance_only(extension: &str) -> bool {
    extension == "KHR_lights_punctual" || APPEARANCE_EXTENSIONS.iter().any(|p| extension.starts_with(p))
}

/// The triangles the document's scene places, in world space.
fn scene_triangles(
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

/// A primitive's triangles, in the mesh's own space.
fn primitive_triangles(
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
    crate::bake::indexed_triangles(&positions, &triples).map_err(|e| {
        problem(PrimitiveProblem::IndexOutOfRange {
            triangle: e.triangle,
            index: e.index,
            vertices: e.positions,
        })
    })
}

/// What an accessor is read as.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Element {
    /// `POSITION`: VEC3 of f32.
    Position,
    /// `indices`: SCALAR of u8, u16 or u32.
    Index,
}

impl Element {
    fn role(self) -> &'static str {
        match self {
            Element::Position => "POSITION",
            Element::Index => "indices",
        }
    }
}

/// The file's buffers, each read when an accessor first needs it.
struct Buffers<'a> {
    base_dir: Option<&'a Path>,
    /// The GLB's binary chunk, until buffer `Bin` takes it.
    blob: Option<Vec<u8>>,
    data: Vec<Option<Vec<u8>>>,
}

impl Buffers<'_> {
    /// Read every element of `accessor` as `element`, each element's bytes
    /// decoded by `decode`, sparse substitutions applied.
    fn read<T>(
        &mut self,
        accessor: &::gltf::Accessor<'_>,
        element: Element,
        path: &Path,
        problem: &dyn Fn(PrimitiveProblem) -> SceneError,
        decode: impl Fn(&[u8]) -> T,
    ) -> Result<Vec<T>, SceneError> {
        let refuse = |reason: String| {
            problem(PrimitiveProblem::Accessor {
                accessor: accessor.index(),
                role: element.role(),
                reason,
            })
        };
        use ::gltf::accessor::{DataType, Dimensions};
        let size = match (element, accessor.dimensions(), accessor.data_type()) {
            (Element::Position, Dimensions::Vec3, DataType::F32) if !accessor.normalized() => 12,
            (Element::Index, Dimensions::Scalar, DataType::U8) => 1,
            (Element::Index, Dimensions::Scalar, DataType::U16) => 2,
            (Element::Index, Dimensions::Scalar, DataType::U32) => 4,
            (_, dimensions, data_type) => {
                let expected = match element {
                    Element::Position => "VEC3 of FLOAT, not normalized",
                    Element::Index => "SCALAR of UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
                };
                return Err(refuse(format!(
                    "holds {dimensions:?} of {data_type:?}{}, and must hold {expected}",
                    if accessor.normalized() {
                        " (normalized)"
                    } else {
                        ""
                    }
                )));
            }
        };
        // Without a buffer view every element would be zero: no geometry,
        // and a count that no bytes of the file bound.
        let Some(view) = accessor.view() else {
            return Err(refuse(
                "has no bufferView (srdh reads no morph targets)".to_owned(),
            ));
        };
        let mut values: Vec<T> = self
            .elements(&view, accessor.offset(), accessor.count(), size, path)?
            .map_err(&refuse)?
            .map(&decode)
            .collect();
        if let Some(sparse) = accessor.sparse() {
            let index_size = sparse.indices().index_type().size();
            let targets: Vec<usize> = self
                .elements(
                    &sparse.indices().view(),
                    sparse.indices().offset(),
                    sparse.count(),
                    index_size,
                    path,
                )?
                .map_err(|e| refuse(format!("sparse indices: {e}")))?
                .map(|b| unsigned(b) as usize)
                .collect();
            let replacements: Vec<T> = self
                .elements(
                    &sparse.values().view(),
                    sparse.values().offset(),
                    sparse.count(),
                    size,
                    path,
                )?
                .map_err(|e| refuse(format!("sparse values: {e}")))?
                .map(&decode)
                .collect();
            let count = values.len();
            for (target, value) in targets.into_iter().zip(replacements) {
                let slot = values
                    .get_mut(target)
                    .ok_or_else(|| refuse(format!("a sparse index {target} is past its {count} elements")))?;
                *slot = value;
            }
        }
        Ok(values)
    }

    /// The `count` elements of `size` bytes, `stride` apart, from byte
    /// `offset` of `view`, each checked to lie in the view and the view in
    /// its buffer. The outer error is the buffer's (it cannot be read), the
    /// inner one the accessor's.
    #[allow(clippy::type_complexity)]
    fn elements<'s>(
        &'s mut self,
        view: &::gltf::buffer::View<'_>,
        offset: usize,
        count: usize,
        size: usize,
        path: &Path,
    ) -> Result<Result<impl Iterator<Item = &'s [u8]> + 's, String>, SceneError> {
        let buffer = view.buffer();
        let data = self.load(&buffer).map_err(|source| SceneError::Gltf {
            path: path.to_owned(),
            source,
        })?;
        let stride = view.stride().unwrap_or(size);
        let view_bytes = view
            .offset()
            .checked_add(view.length())
            .and_then(|end| data.get(view.offset()..end));
        let Some(view_bytes) = view_bytes else {
            return Ok(Err(format!(
                "its buffer view {} (bytes {}, {} long) lies outside buffer {} ({} bytes)",
                view.index(),
                view.offset(),
                view.length(),
                buffer.index(),
                data.len()
            )));
        };
        if stride < size {
            return Ok(Err(format!(
                "its buffer view {} has a stride of {stride} bytes, less than an element's {size}",
                view.index()
            )));
        }
        let end = match count.checked_sub(1) {
            None => Some(offset),
            Some(last) => last
                .checked_mul(stride)
                .and_then(|n| n.checked_add(offset))
                .and_then(|n| n.checked_add(size)),
        };
        match end {
            Some(end) if end <= view_bytes.len() => {
                Ok(Ok((0..count).map(move |i| &view_bytes[offset + i * stride..][..size])))
            }
            _ => Ok(Err(format!(
                "{count} elements of {size} bytes, {stride} apart from byte {offset}, do not fit its buffer view {} ({} bytes)",
                view.index(),
                view_bytes.len()
            ))),
        }
    }

    /// The bytes of `buffer` (its first `byteLength`), read on first use.
    fn load(&mut self, buffer: &::gltf::Buffer<'_>) -> Result<&[u8], GltfError> {
        let index = buffer.index();
        let fail = |reason: String| GltfError::Buffer {
            buffer: index,
            reason,
        };
        if self.data.get(index).is_some_and(Option::is_none) {
            let mut bytes = match buffer.source() {
                ::gltf::buffer::Source::Bin => self.blob.take().ok_or_else(|| {
                    fail("refers to the GLB binary chunk, which the file does not have".to_owned())
                })?,
                ::gltf::buffer::Source::Uri(uri) => self.read_uri(index, uri)?,
            };
            if bytes.len() < buffer.length() {
                return Err(fail(format!(
                    "has {} bytes, fewer than its byteLength {}",
                    bytes.len(),
                    buffer.length()
                )));
            }
            bytes.truncate(buffer.length());
            self.data[index] = Some(bytes);
        }
        Ok(self.data.get(index).and_then(Option::as_deref).unwrap_or(&[]))
    }

    /// The bytes a buffer's URI names: a base64 `data:` URI, or a file
    /// relative to the glTF's directory.
    fn read_uri(&self, buffer: usize, uri: &str) -> Result<Vec<u8>, GltfError> {
        let fail = |reason: String| GltfError::Buffer { buffer, reason };
        if let Some(data) = uri.strip_prefix("data:") {
            let Some((_media_type, payload)) = data.split_once(";base64,") else {
                return Err(fail("a data: URI that is not base64".to_owned()));
            };
            return base64::engine::general_purpose::STANDARD
                .decode(payload)
                .map_err(|e| fail(format!("a data: URI whose base64 does not decode: {e}")));
        }
        if let Some(scheme) = uri_scheme(uri) {
            return Err(fail(format!(
                "the URI scheme {scheme}: is not supported (only relative paths and data: URIs are)"
            )));
        }
        let relative = percent_decode(uri).ok_or_else(|| {
            fail(format!(
                "the URI {uri:?} has a malformed %-escape or is not UTF-8 once decoded"
            ))
        })?;
        let Some(base_dir) = self.base_dir else {
            return Err(fail(format!(
                "refers to the file {relative:?}, and the glTF was given without a directory"
            )));
        };
        let file = base_dir.join(relative);
        let read = crate::input::check_regular_file(&file).and_then(|()| std::fs::read(&file));
        read.map_err(|source| GltfError::BufferRead {
            buffer,
            path: file,
            source,
        })
    }
}

/// A little-endian unsigned integer of 1, 2 or 4 bytes (the index types).
fn unsigned(bytes: &[u8]) -> u32 {
    match bytes {
        [b] => u32::from(*b),
        [b0, b1] => u32::from(u16::from_le_bytes([*b0, *b1])),
        _ => u32::from_le_bytes(le4(bytes)),
    }
}

/// The first four bytes of `bytes` (callers pass at least four).
fn le4(bytes: &[u8]) -> [u8; 4] {
    [bytes[0], bytes[1], bytes[2], bytes[3]]
}

/// The scheme of an absolute URI (`http` of `http://…`), or `None` for a
/// relative reference: RFC 3986's `ALPHA *( ALPHA / DIGIT / "+" / "-" /
/// "." )` before the first `:`.
fn uri_scheme(uri: &str) -> Option<&str> {
    let (scheme, _) = uri.split_once(':')?;
    let mut chars = scheme.chars();
    let first = chars.next()?;
    (first.is_ascii_alphabetic() && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.')))
        .then_some(scheme)
}

/// `text` with each `%XX` replaced by the byte it encodes; `None` for a
/// malformed escape or a result that is not UTF-8.
fn percent_decode(text: &str) -> Option<String> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes.get(i + 1..i + 3)?;
            if !hex.iter().all(u8::is_ascii_hexdigit) {
                return None;
            }
            out.push(u8::from_str_radix(std::str::from_utf8(hex).ok()?, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::{json, Value};

    /// A glTF document being written: buffer 0's bytes, its views and the
    /// accessors over them.
    #[derive(Default)]
    struct Doc {
        bin: Vec<u8>,
        views: Vec<Value>,
        accessors: Vec<Value>,
    }

    impl Doc {
        /// A view of `bytes`, appended to the buffer at a 4-byte boundary.
        fn view(&mut self, bytes: &[u8]) -> usize {
            let offset = self.bin.len();
            self.bin.extend_from_slice(bytes);
            self.bin.resize(self.bin.len().next_multiple_of(4), 0);
            self.views
                .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
            self.views.len() - 1
        }

        fn accessor(&mut self, accessor: Value) -> usize {
            self.accessors.push(accessor);
            self.accessors.len() - 1
        }

        fn positions(&mut self, points: &[[f32; 3]]) -> usize {
            let bytes: Vec<u8> = points.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
            let view = self.view(&bytes);
            self.accessor(json!({
                "bufferView": view, "componentType": 5126, "count": points.len(), "type": "VEC3",
                "min": [0, 0, 0], "max": [1, 1, 1],
            }))
        }

        /// An index accessor of `component` (5121 u8, 5123 u16, 5125 u32).
        fn indices(&mut self, component: u32, indices: &[u32]) -> usize {
            let bytes: Vec<u8> = match component {
                5121 => indices.iter().map(|&i| i as u8).collect(),
                5123 => indices.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect(),
                _ => indices.iter().flat_map(|&i| i.to_le_bytes()).collect(),
            };
            let view = self.view(&bytes);
            self.accessor(json!({
                "bufferView": view, "componentType": component, "count": indices.len(), "type": "SCALAR",
            }))
        }

        /// The document: `rest` (nodes, meshes, scenes, …) with the
        /// buffer, views and accessors; the buffer's `uri` if given.
        fn json(&self, rest: &Value, uri: Option<&str>) -> String {
            let mut buffer = json!({"byteLength": self.bin.len()});
            if let Some(uri) = uri {
                buffer["uri"] = json!(uri);
            }
            let mut root = json!({
                "asset": {"version": "2.0"},
                "buffers": [buffer],
                "bufferViews": self.views,
                "accessors": self.accessors,
            });
            for (key, value) in rest.as_object().unwrap() {
                root[key] = value.clone();
            }
            root.to_string()
        }

        fn glb(&self, rest: &Value) -> Vec<u8> {
            glb_bytes(&self.json(rest, None), &self.bin).unwrap()
        }
    }

    fn load(bytes: &[u8]) -> Result<Vec<Triangle>, SceneError> {
        parse_gltf(bytes, None, "t.glb")
    }

    fn gltf_error(bytes: &[u8]) -> GltfError {
        match load(bytes) {
            Err(SceneError::Gltf { source, .. }) => source,
            other => panic!("expected a glTF error, got {other:?}"),
        }
    }

    const SQUARE: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];

    /// A scene of two meshes under a translated root: one indexed (a list
    /// and a strip), one a non-indexed fan; a third mesh sits in another
    /// scene.
    fn hierarchy() -> (Doc, Value) {
        let mut doc = Doc::default();
        let square = doc.positions(&SQUARE);
        let list = doc.indices(5123, &[0, 1, 2, 2, 1, 3]);
        let strip = doc.indices(5121, &[0, 1, 2, 3]);
        let fan = doc.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]);
        let s = 0.5f32.sqrt();
        let rest = json!({
            "scene": 1,
            "scenes": [{"nodes": [3]}, {"nodes": [0]}],
            "nodes": [
                {"translation": [10, 0, 0], "children": [1, 2]},
                // Scale 2, then a quarter turn about z: (x, y, z) -> (-2y, 2x, 2z).
                {"rotation": [0, 0, s, s], "scale": [2, 2, 2], "mesh": 0},
                // Column-major: (x, y, z) -> (y, x, z + 5).
                {"matrix": [0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 5, 1], "mesh": 1},
                {"mesh": 2},
            ],
            "meshes": [
                {"name": "square", "primitives": [
                    {"attributes": {"POSITION": square}, "indices": list},
                    {"attributes": {"POSITION": square}, "indices": strip, "mode": 5},
                ]},
                {"primitives": [{"attributes": {"POSITION": fan}, "mode": 6}]},
                {"primitives": [{"attributes": {"POSITION": square}, "indices": list}]},
            ],
        });
        (doc, rest)
    }

    /// The world-space triangles of [`hierarchy`], worked out by hand.
    fn hierarchy_expected() -> Vec<[[f32; 3]; 3]> {
        let first = |[x, y, z]: [f32; 3]| [10.0 - 2.0 * y, 2.0 * x, 2.0 * z];
        let second = |[x, y, z]: [f32; 3]| [y + 10.0, x, z + 5.0];
        let p = SQUARE;
        let f = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let mut expected = Vec::new();
        // The list, then the strip: (0, 1, 2), then (1, 3, 2) (odd: last two swapped).
        for t in [[0, 1, 2], [2, 1, 3], [0, 1, 2], [1, 3, 2]] {
            expected.push(t.map(|i| first(p[i])));
        }
        // The fan: (1, 2, 0), (2, 3, 0).
        for t in [[1, 2, 0], [2, 3, 0]] {
            expected.push(t.map(|i| second(f[i])));
        }
        expected
    }

    fn assert_close(got: &[Triangle], expected: &[[[f32; 3]; 3]]) {
        assert_eq!(got.len(), expected.len(), "{got:?}");
        for (g, e) in got.iter().zip(expected) {
            let close =
                g.v.iter()
                    .flatten()
                    .zip(e.iter().flatten())
                    .all(|(a, b)| (a - b).abs() < 1e-5);
            assert!(close, "got {:?}, expected {e:?}", g.v);
        }
    }

    #[test]
    fn the_default_scene_is_placed_in_world_space() {
        let (doc, rest) = hierarchy();
        assert_close(&load(&doc.glb(&rest)).unwrap(), &hierarchy_expected());
        // Without a default scene, the first: the third mesh, untransformed.
        let mut first = rest.clone();
        first.as_object_mut().unwrap().remove("scene");
        let got = load(&doc.glb(&first)).unwrap();
        assert_close(
            &got,
            &[
                [SQUARE[0], SQUARE[1], SQUARE[2]],
                [SQUARE[2], SQUARE[1], SQUARE[3]],
            ],
        );
    }

    #[test]
    fn a_gltf_reads_external_and_data_uri_buffers() {
        let (doc, rest) = hierarchy();
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("the data.bin"), &doc.bin).unwrap();
        let path = dir.path().join("scene.gltf");
        std::fs::write(&path, doc.json(&rest, Some("the%20data.bin"))).unwrap();
        assert_close(&load_gltf(&path).unwrap(), &hierarchy_expected());
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&doc.bin)
        );
        let json = doc.json(&rest, Some(&uri));
        assert_close(&load(json.as_bytes()).unwrap(), &hierarchy_expected());
        // Without a directory an external file cannot be found.
        let err = gltf_error(doc.json(&rest, Some("the%20data.bin")).as_bytes());
        assert!(err.to_string().contains("without a directory"), "{err}");
        // A missing file names itself.
        std::fs::remove_file(dir.path().join("the data.bin")).unwrap();
        let err = load_gltf(&path).unwrap_err();
        let text = err.to_string();
        assert!(
            matches!(
                err,
                SceneError::Gltf {
                    source: GltfError::BufferRead { buffer: 0, .. },
                    ..
                }
            ),
            "{text}"
        );
        assert!(
            text.contains("scene.gltf: buffer 0: cannot read") && text.contains("the data.bin"),
            "{text}"
        );
        for (uri, needle) in [
            ("http://example.com/b.bin", "scheme http"),
            ("data:application/octet-stream,abc", "not base64"),
            ("data:;base64,@@@@", "does not decode"),
            ("bad%zz.bin", "malformed %-escape"),
            ("bad%ff.bin", "not UTF-8"),
        ] {
            let err = gltf_error(doc.json(&rest, Some(uri)).as_bytes());
            assert!(matches!(err, GltfError::Buffer { buffer: 0, .. }), "{uri}: {err}");
            assert!(err.to_string().contains(needle), "{uri}: {err}");
        }
    }

    #[test]
    fn points_and_lines_are_refused_naming_the_mesh_and_primitive() {
        for (mode, name) in [(0, "POINTS"), (1, "LINES"), (2, "LINE_LOOP"), (3, "LINE_STRIP")] {
            let mut doc = Doc::default();
            let p = doc.positions(&SQUARE);
            let rest = json!({
                "scenes": [{"nodes": [0, 1]}],
                "nodes": [{"mesh": 0}, {"mesh": 1}],
                "meshes": [
                    {"primitives": [{"attributes": {"POSITION": p}, "indices": doc.indices(5125, &[0, 1, 2])}]},
                    {"name": "wire", "primitives": [
                        {"attributes": {"POSITION": p}, "indices": doc.indices(5125, &[0, 1, 2])},
                        {"attributes": {"POSITION": p}, "mode": mode},
                    ]},
                ],
            });
            let err = gltf_error(&doc.glb(&rest));
            assert!(
                matches!(
                    &err,
                    GltfError::Primitive {
                        at: PrimitiveAt { node: 1, mesh: 1, primitive: 1, .. },
                        problem: PrimitiveProblem::NotTriangles { mode },
                    } if *mode == name
                ),
                "{err}"
            );
            assert!(
                err.to_string().starts_with(&format!(
                    "mesh 1 (\"wire\"), primitive 1 (placed by node 1): its mode is {name}"
                )),
                "{err}"
            );
        }
    }

    #[test]
    fn broken_primitives_say_which_and_why() {
        let problem = |doc: &Doc, primitive: Value| {
            let rest = json!({
                "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
                "meshes": [{"primitives": [primitive]}],
            });
            match gltf_error(&doc.glb(&rest)) {
                GltfError::Primitive { problem, .. } => problem,
                other => panic!("{other}"),
            }
        };
        let mut doc = Doc::default();
        let p = doc.positions(&SQUARE);
        let far = doc.indices(5123, &[0, 1, 2, 3, 1, 7]);
        assert_eq!(
            problem(&doc, json!({"attributes": {"POSITION": p}, "indices": far})),
            PrimitiveProblem::IndexOutOfRange {
                triangle: 1,
                index: 7,
                vertices: 4
            }
        );
        let four = doc.indices(5121, &[0, 1, 2, 3]);
        assert_eq!(
            problem(&doc, json!({"attributes": {"POSITION": p}, "indices": four})),
            PrimitiveProblem::PartialTriangle { count: 4 }
        );
        assert_eq!(
            problem(&doc, json!({"attributes": {"POSITION": p}, "mode": 4})),
            PrimitiveProblem::PartialTriangle { count: 4 }
        );
        // The crate's validation already refuses a primitive without positions.
        let rest = json!({
            "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"NORMAL": p}}]}],
        });
        let err = gltf_error(&doc.glb(&rest));
        assert!(
            err.to_string().contains("POSITION") && matches!(err, GltfError::Parse { .. }),
            "{err}"
        );
        // Accessors of the wrong type, past their view, without one.
        let vec2 = doc.accessor(json!({
            "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC2", "min": [0, 0, 0], "max": [1, 1, 1],
        }));
        let long = doc.accessor(json!({
            "bufferView": 0, "componentType": 5126, "count": 5, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 1],
        }));
        let offset = doc.accessor(json!({
            "bufferView": 0, "byteOffset": 4, "componentType": 5126, "count": 4, "type": "VEC3",
            "min": [0, 0, 0], "max": [1, 1, 1],
        }));
        let float_indices =
            doc.accessor(json!({"bufferView": 0, "componentType": 5126, "count": 3, "type": "SCALAR"}));
        for (primitive, needle) in [
            (
                json!({"attributes": {"POSITION": vec2}}),
                "must hold VEC3 of FLOAT",
            ),
            (
                json!({"attributes": {"POSITION": long}}),
                "do not fit its buffer view 0",
            ),
            (json!({"attributes": {"POSITION": offset}}), "from byte 4"),
            (
                json!({"attributes": {"POSITION": p}, "indices": float_indices}),
                "must hold SCALAR of UNSIGNED",
            ),
        ] {
            let got = problem(&doc, primitive.clone());
            assert!(
                matches!(got, PrimitiveProblem::Accessor { .. }),
                "{primitive}: {got}"
            );
            assert!(got.to_string().contains(needle), "{primitive}: {got}");
        }
        // A view past the end of its buffer.
        let mut short = Doc::default();
        let p = short.positions(&SQUARE);
        short.views[0]["byteLength"] = json!(60);
        let got = problem(&short, json!({"attributes": {"POSITION": p}}));
        assert!(got.to_string().contains("lies outside buffer 0"), "{got}");
    }

    #[test]
    fn sparse_positions_replace_their_elements() {
        let mut doc = Doc::default();
        let base = doc.positions(&SQUARE[..3]);
        let indices = doc.view(&[2]);
        let values = doc.view(
            &[5.0f32, 6.0, 7.0]
                .iter()
                .flat_map(|x| x.to_le_bytes())
                .collect::<Vec<_>>(),
        );
        doc.accessors[base]["sparse"] = json!({
            "count": 1,
            "indices": {"bufferView": indices, "componentType": 5121},
            "values": {"bufferView": values},
        });
        let rest = json!({
            "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": base}}]}],
        });
        let got = load(&doc.glb(&rest)).unwrap();
        assert_eq!(got[0].v, [SQUARE[0], SQUARE[1], [5.0, 6.0, 7.0]]);
        // A sparse index past the accessor's elements.
        let far = doc.view(&[3]);
        doc.accessors[base]["sparse"]["indices"]["bufferView"] = json!(far);
        let err = gltf_error(&doc.glb(&rest));
        assert!(
            err.to_string().contains("sparse index 3 is past its 3 elements"),
            "{err}"
        );
    }

    #[test]
    fn hierarchies_that_are_not_trees_are_refused() {
        let mut doc = Doc::default();
        let p = doc.positions(&SQUARE[..3]);
        let meshes = json!([{"primitives": [{"attributes": {"POSITION": p}}]}]);
        for (nodes, roots) in [
            (
                json!([{"children": [1]}, {"children": [0], "mesh": 0}]),
                json!([0]),
            ),
            (
                json!([{"children": [2]}, {"children": [2]}, {"mesh": 0}]),
                json!([0, 1]),
            ),
            (json!([{"mesh": 0}]), json!([0, 0])),
        ] {
            let rest = json!({"scenes": [{"nodes": roots}], "nodes": nodes, "meshes": meshes});
            let err = gltf_error(&doc.glb(&rest));
            assert!(
                matches!(err, GltfError::NodeRepeated { scene: 0, .. }),
                "{nodes}: {err}"
            );
        }
        // A deep chain is fine (no recursion).
        let depth = 10_000;
        let mut chain: Vec<Value> = (1..depth).map(|i| json!({"children": [i]})).collect();
        chain.push(json!({"mesh": 0, "translation": [1, 2, 3]}));
        let rest = json!({"scenes": [{"nodes": [0]}], "nodes": chain, "meshes": meshes});
        assert_eq!(load(&doc.glb(&rest)).unwrap()[0].v[0], [1.0, 2.0, 3.0]);
    }

    #[test]
    fn files_that_are_not_gltf_or_not_supported_are_parse_errors() {
        let (doc, rest) = hierarchy();
        let glb = doc.glb(&rest);
        for (bytes, needle) in [
            (b"glTF\x02\0".to_vec(), "a GLB header is 12 bytes"),
            (b"glTF\x02\0\0\0\x04\0\0\0".to_vec(), "less than its own 12"),
            (glb[..glb.len() - 9].to_vec(), "not a valid glTF 2.0 file"),
            (b"{\"asset\": 3}".to_vec(), "not a valid glTF 2.0 file"),
            (b"\xff\xfe".to_vec(), "not a valid glTF 2.0 file"),
        ] {
            let err = gltf_error(&bytes);
            assert!(matches!(err, GltfError::Parse { .. }), "{err}");
            assert!(err.to_string().contains(needle), "{err}");
        }
        // An attribute naming an accessor that does not exist.
        let mut bad = rest.clone();
        bad["meshes"][1]["primitives"][0]["attributes"]["POSITION"] = json!(99);
        let err = gltf_error(&doc.glb(&bad));
        assert!(err.to_string().contains("accessor 99 does not exist"), "{err}");
        // Extensions: geometry ones refused, appearance ones read past.
        let mut draco = rest.clone();
        draco["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
        draco["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
        let err = gltf_error(&doc.glb(&draco));
        assert_eq!(
            err.to_string(),
            "requires the extension KHR_draco_mesh_compression, which srdh does not read"
        );
        let mut unlit = rest.clone();
        unlit["extensionsUsed"] = json!(["KHR_materials_unlit", "KHR_texture_basisu"]);
        unlit["extensionsRequired"] = json!(["KHR_materials_unlit", "KHR_texture_basisu"]);
        assert_close(&load(&doc.glb(&unlit)).unwrap(), &hierarchy_expected());
        // No scene, and a scene of nothing.
        let mut none = rest.clone();
        let root = none.as_object_mut().unwrap();
        root.remove("scene");
        root.remove("scenes");
        assert!(matches!(gltf_error(&doc.glb(&none)), GltfError::NoScene));
        let empty = json!({"scenes": [{"nodes": [0]}], "nodes": [{}]});
        assert!(matches!(
            load(&doc.glb(&empty)),
            Err(SceneError::EmptyMesh { .. })
        ));
    }

    #[test]
    fn vertices_pass_the_checks_obj_vertices_do() {
        let mut doc = Doc::default();
        let p = doc.positions(&SQUARE[..3]);
        let scene = |node: Value| {
            json!({
                "scenes": [{"nodes": [0, 1]}], "nodes": [{"mesh": 0}, node],
                "meshes": [{"primitives": [{"attributes": {"POSITION": p}}]}],
            })
        };
        let err = load(&doc.glb(&scene(json!({"mesh": 0, "translation": [3e38, 0, 0]})))).unwrap_err();
        assert!(
            matches!(err, SceneError::VertexOutOfRange { triangle: 1, .. }),
            "{err}"
        );
        // Scales whose product leaves single precision.
        let mut nested = scene(json!({"scale": [3e38, 3e38, 1], "children": [2]}));
        let child = json!({"mesh": 0, "scale": [3e38, 3e38, 1]});
        nested["nodes"].as_array_mut().unwrap().push(child);
        let err = load(&doc.glb(&nested)).unwrap_err();
        assert!(
            matches!(err, SceneError::NonFiniteVertex { triangle: 1, .. }),
            "{err}"
        );
        let err = gltf_error(&doc.glb(&scene(json!({"mesh": 0, "rotation": [0, 0, 0, 0]}))));
        assert!(matches!(err, GltfError::Node { node: 1, .. }), "{err}");
    }

    #[test]
    fn glb_chunks_are_padded_to_four_bytes() {
        let bytes = glb_bytes("{}", &[1, 2, 3, 4, 5]).unwrap();
        assert_eq!(bytes.len(), 12 + 8 + 4 + 8 + 8);
        assert_eq!(&bytes[..12], b"glTF\x02\0\0\0\x28\0\0\0");
        assert_eq!(&bytes[12..24], b"\x04\0\0\0JSON{}  ");
        assert_eq!(&bytes[24..40], b"\x08\0\0\0BIN\0\x01\x02\x03\x04\x05\0\0\0");
        assert_eq!(glb_bytes("{}", &[]).unwrap().len(), 24);
    }
}

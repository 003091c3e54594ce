//! Why a scene could not be loaded, and where in its files.

use super::MAX_COORDINATE;
use crate::scene::gltf::GltfError;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

/// A place in a text file, both counted from 1 (columns in characters).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    /// Line, from 1.
    pub line: usize,
    /// Column, from 1.
    pub column: usize,
}

impl Location {
    /// The location of byte offset `offset` of `text`.
    pub(super) fn of_offset(text: &str, offset: usize) -> Location {
        let before = text.get(..offset).unwrap_or(text);
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        Location {
            line: before.matches('\n').count() + 1,
            column: before[line_start..].chars().count() + 1,
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

/// `path:line:column` when the location is known, `path` otherwise.
struct At<'a>(&'a Path, &'a Option<Location>);

impl fmt::Display for At<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.1 {
            Some(at) => write!(f, "{}:{at}", self.0.display()),
            None => write!(f, "{}", self.0.display()),
        }
    }
}

/// Where in an OBJ file an [`ObjProblem`] arose.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObjLocation {
    /// The line that failed to parse.
    Line(usize),
    /// The OBJ parser checks face indices only when it closes a group (at
    /// the next `g`, `o` or `usemtl` line, or the end of the file): the bad
    /// face is in the group that ends at this line.
    GroupEndingAt(usize),
}

impl fmt::Display for ObjLocation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ObjLocation::Line(line) => write!(f, "line {line}"),
            ObjLocation::GroupEndingAt(line) => write!(f, "a face of the group ending at line {line}"),
        }
    }
}

/// What the OBJ parser found wrong: the project's own names for the
/// parser's errors, so that no parser type is part of this API.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ObjProblem {
    /// A line holds a character the format does not allow.
    #[error("unrecognized character")]
    UnrecognizedCharacter,
    /// A `v` line whose numbers do not parse.
    #[error("position parse error")]
    Position,
    /// A `v` line whose `w` is zero.
    #[error("position scaled by a zero w")]
    ScalingByZero,
    /// A `v` line whose colour has too many or too few components.
    #[error("vertex colour parse error")]
    Color,
    /// A `vn` line whose numbers do not parse.
    #[error("normal parse error")]
    Normal,
    /// A `vt` line whose numbers do not parse.
    #[error("texture coordinate parse error")]
    TexCoord,
    /// An `f` line that does not parse.
    #[error("face parse error")]
    Face,
    /// A `mtllib` or `usemtl` line that does not parse.
    #[error("material parse error")]
    Material,
    /// An `o` or `g` line without a valid name.
    #[error("invalid object name")]
    ObjectName,
    /// A face the triangulation cannot split.
    #[error("invalid polygon")]
    Polygon,
    /// A face refers to a position the file does not define.
    #[error("face vertex index out of bounds")]
    FaceVertexOutOfBounds,
    /// A face refers to a texture coordinate the file does not define.
    #[error("face texture coordinate index out of bounds")]
    FaceTexCoordOutOfBounds,
    /// A face refers to a normal the file does not define.
    #[error("face normal index out of bounds")]
    FaceNormalOutOfBounds,
    /// A face refers to a vertex colour the file does not define.
    #[error("face vertex colour index out of bounds")]
    FaceColorOutOfBounds,
    /// Reading the text failed, or the parser gave no reason.
    #[error("read error")]
    Read,
}

/// Why a scene could not be loaded. Every variant names the file, and the
/// line where one is known.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The scene description could not be read (missing, unreadable, not UTF-8).
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The `scene.toml`.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// The description is not valid TOML.
    #[error("{}: TOML syntax error: {message}", At(path, location))]
    Syntax {
        /// The `scene.toml`.
        path: PathBuf,
        /// Where the parser stopped.
        location: Option<Location>,
        /// The TOML parser's message.
        message: String,
    },
    /// Valid TOML that is not a scene description: an unknown or missing
    /// field, or a value of the wrong type.
    #[error("{}: {message}", At(path, location))]
    Schema {
        /// The `scene.toml`.
        path: PathBuf,
        /// The offending key or value.
        location: Option<Location>,
        /// What is wrong (the deserializer's message, e.g. "unknown field `foo`, expected ...").
        message: String,
    },
    /// A field has a value no scene can have.
    #[error("{}: {field}: {reason}", At(path, location))]
    Invalid {
        /// The `scene.toml`.
        path: PathBuf,
        /// The value's location.
        location: Option<Location>,
        /// The field, e.g. `camera.fov_y_deg` or `lights[1].position`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The mesh file (or a file it refers to) could not be read.
    #[error("cannot read mesh {}: {source}", path.display())]
    MeshRead {
        /// The mesh file.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// A line of the mesh is not UTF-8 text.
    #[error("{}: line {line}: not UTF-8 text (is it an OBJ file?)", path.display())]
    ObjNotUtf8 {
        /// The OBJ file.
        path: PathBuf,
        /// The line, from 1.
        line: usize,
    },
    /// The OBJ parser rejected the mesh.
    #[error("{}: {location}: {problem}", path.display())]
    Obj {
        /// The OBJ file.
        path: PathBuf,
        /// Where.
        location: ObjLocation,
        /// What is wrong.
        problem: ObjProblem,
    },
    /// The glTF file (`.gltf` or `.glb`) cannot be loaded.
    #[error("{}: {source}", path.display())]
    Gltf {
        /// The glTF file.
        path: PathBuf,
        /// What is wrong, and where in the file.
        source: GltfError,
    },
    /// A face refers to a texture coordinate or normal (or position) by an
    /// index no file can satisfy: 0, a relative index reaching before the
    /// first element, or one past 2³²−1. Checked before tobj sees the line,
    /// whose index arithmetic would overflow on such values.
    #[error("{}: line {line}: face index {index} refers to no {kind} ({defined} defined so far)", path.display())]
    ObjIndex {
        /// The OBJ file.
        path: PathBuf,
        /// The face's line.
        line: usize,
        /// The index as written.
        index: i64,
        /// `position`, `texture coordinate` or `normal`.
        kind: &'static str,
        /// How many of that kind the file had defined before the line.
        defined: usize,
    },
    /// The mesh has no triangles (faces of fewer than three vertices are not
    /// surfaces and do not count).
    #[error("{}: the mesh has no triangles", path.display())]
    EmptyMesh {
        /// The mesh file.
        path: PathBuf,
    },
    /// A triangle has a NaN or infinite coordinate.
    #[error("{}: triangle {triangle} (counting from 0 in file order) has a non-finite vertex {vertex:?}", path.display())]
    NonFiniteVertex {
        /// The mesh file.
        path: PathBuf,
        /// Index of the triangle in the loaded triangle list.
        triangle: usize,
        /// The offending vertex.
        vertex: [f32; 3],
    },
    /// A vertex lies beyond ±[`MAX_COORDINATE`]: its differences with
    /// other points could overflow single precision in the box test.
    #[error(
        "{}: triangle {triangle} (counting from 0 in file order) has a vertex {vertex:?} beyond ±{MAX_COORDINATE:e}, where single-precision differences overflow",
        path.display()
    )]
    VertexOutOfRange {
        /// The mesh file.
        path: PathBuf,
        /// Index of the triangle in the loaded triangle list.
        triangle: usize,
        /// The offending vertex.
        vertex: [f32; 3],
    },
    /// Rendering rays from the scene needs a camera, and the file gives
    /// none (a `scene.toml` without `[camera]`, or a bare mesh).
    #[error("{} gives no camera, which rendering rays from the scene needs (a scene.toml's [camera] table)", path.display())]
    NoCamera {
        /// The `scene.toml` or bare mesh.
        path: PathBuf,
    },
    /// Rendering shadow rays needs at least one light, and the file gives
    /// none (a `scene.toml` without `[[lights]]`, or a bare mesh).
    #[error("{} gives no lights, which rendering shadow rays from the scene needs (a scene.toml's [[lights]] tables)", path.display())]
    NoLights {
        /// The `scene.toml` or bare mesh.
        path: PathBuf,
    },
}

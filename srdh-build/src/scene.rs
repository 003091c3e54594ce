//! Scenes: triangles, a camera and lights, as `scene.toml` describes them
//! (`FORMATS.md` in the shared data fixes the format), and the meshes they
//! name: OBJ here, glTF in [`crate::gltf`].

use crate::gltf::GltfError;
use glam::DVec3;
use serde::Deserialize;
use srdh_core::Triangle;
use std::fmt;
use std::io::{self, BufRead, BufReader, Read};
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub eye: [f64; 3],
    /// Point the camera looks at.
    pub target: [f64; 3],
    /// Up hint.
    pub up: [f64; 3],
    /// Vertical (and, the image being square, horizontal) field of view, degrees.
    pub fov_y_deg: f64,
}

/// A light that shadow rays are aimed at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// A point light.
    Point {
        /// Its position.
        position: [f64; 3],
    },
    /// A parallelogram area light: points `corner + a·edge_u + b·edge_v`, `a, b ∈ [0, 1]`.
    Quad {
        /// One corner.
        corner: [f64; 3],
        /// First edge from the corner.
        edge_u: [f64; 3],
        /// Second edge from the corner.
        edge_v: [f64; 3],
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
    fn of_offset(text: &str, offset: usize) -> Location {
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

impl ObjProblem {
    /// The project's name for one of the parser's errors, and whether the
    /// parser reports it only when the face's group ends.
    fn of(error: &tobj::LoadError) -> (ObjProblem, bool) {
        use tobj::LoadError as E;
        match error {
            E::UnrecognizedCharacter => (ObjProblem::UnrecognizedCharacter, false),
            E::PositionParseError => (ObjProblem::Position, false),
            E::ScalingByZeroError => (ObjProblem::ScalingByZero, false),
            E::ColorParseError => (ObjProblem::Color, false),
            E::NormalParseError => (ObjProblem::Normal, false),
            E::TexcoordParseError => (ObjProblem::TexCoord, false),
            E::FaceParseError => (ObjProblem::Face, false),
            E::MaterialParseError => (ObjProblem::Material, false),
            E::InvalidObjectName => (ObjProblem::ObjectName, false),
            E::InvalidPolygon => (ObjProblem::Polygon, true),
            E::FaceVertexOutOfBounds => (ObjProblem::FaceVertexOutOfBounds, true),
            E::FaceTexCoordOutOfBounds => (ObjProblem::FaceTexCoordOutOfBounds, true),
            E::FaceNormalOutOfBounds => (ObjProblem::FaceNormalOutOfBounds, true),
            E::FaceColorOutOfBounds => (ObjProblem::FaceColorOutOfBounds, true),
            _ => (ObjProblem::Read, false),
        }
    }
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

/// The largest coordinate magnitude a scene's vertices may have: two
/// points within ±`MAX_COORDINATE` differ by at most `f32::MAX`, so no
/// vertex − origin difference of the box or triangle test overflows for
/// rays from within the same range.
pub const MAX_COORDINATE: f32 = f32::MAX / 2.0;

/// The parsed `scene.toml`: everything but the triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneDescription {
    /// The mesh path as written in the file (relative to the file's directory
    /// unless absolute).
    pub mesh: PathBuf,
    /// The camera, if the file gives one (only rendering needs it).
    pub camera: Option<Camera>,
    /// The lights, in file order; none if the file gives none (only
    /// rendering needs them).
    pub lights: Vec<Light>,
}

// The file's shape. `Spanned` keeps each value's byte range, so validation
// errors can point at a line, not just name a field.

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneToml {
    mesh: Spanned<String>,
    // Both needed only by what renders rays from the scene.
    camera: Option<CameraToml>,
    lights: Option<Spanned<Vec<Spanned<LightToml>>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraToml {
    eye: Spanned<[f64; 3]>,
    target: Spanned<[f64; 3]>,
    up: Spanned<[f64; 3]>,
    fov_y_deg: Spanned<f64>,
}

// Not a serde-tagged enum: those buffer their content, which drops the spans,
// and their errors cannot say which light is wrong.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LightToml {
    kind: Spanned<String>,
    position: Option<Spanned<[f64; 3]>>,
    corner: Option<Spanned<[f64; 3]>>,
    edge_u: Option<Spanned<[f64; 3]>>,
    edge_v: Option<Spanned<[f64; 3]>>,
}

/// A value no camera or light can have: which field, and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct ValueError {
    /// The field, as `scene.toml` names it: `eye`, `target`, `up`,
    /// `fov_y_deg`, `position`, `corner`, `edge_u` or `edge_v`.
    pub field: &'static str,
    /// What is wrong with it.
    pub reason: String,
}

impl ValueError {
    fn new(field: &'static str, reason: impl Into<String>) -> ValueError {
        ValueError {
            field,
            reason: reason.into(),
        }
    }
}

/// `v`, if every coordinate is finite in single precision (rays are).
fn single_precision(field: &'static str, v: [f64; 3]) -> Result<[f64; 3], ValueError> {
    if v.iter().all(|&x| x.is_finite() && x.abs() <= f64::from(f32::MAX)) {
        Ok(v)
    } else {
        Err(ValueError::new(
            field,
            format!("{v:?} is not finite in single precision"),
        ))
    }
}

impl Camera {
    /// The up hint of a camera given only by eye and target (`srdh bake
    /// --camera`, [`Camera::framing`]): +y, as in glTF.
    pub const DEFAULT_UP: [f64; 3] = [0.0, 1.0, 0.0];
    /// The field of view of a camera given only by eye and target, degrees.
    pub const DEFAULT_FOV_Y_DEG: f64 = 60.0;

    /// A camera, checked as a `scene.toml`'s: every coordinate finite in
    /// single precision, `0 < fov_y_deg < 180`, `eye ≠ target`, and `up`
    /// not parallel to the view direction.
    ///
    /// # Errors
    /// A [`ValueError`] naming the first field that fails.
    pub fn new(eye: [f64; 3], target: [f64; 3], up: [f64; 3], fov_y_deg: f64) -> Result<Camera, ValueError> {
        let eye = single_precision("eye", eye)?;
        let target = single_precision("target", target)?;
        let up = single_precision("up", up)?;
        if !(fov_y_deg > 0.0 && fov_y_deg < 180.0) {
            return Err(ValueError::new(
                "fov_y_deg",
                format!("{fov_y_deg} is not strictly between 0 and 180 degrees"),
            ));
        }
        // In f64 so that these checks do not themselves overflow or underflow.
        let forward = dvec(target) - dvec(eye);
        if forward == DVec3::ZERO {
            return Err(ValueError::new(
                "target",
                "equals the eye, so there is no viewing direction",
            ));
        }
        // The sine of the angle between up and the view direction; the camera
        // basis needs `forward × up` to have a direction.
        let sine = forward.normalize().cross(dvec(up).normalize_or_zero()).length();
        if sine < 1e-6 {
            return Err(ValueError::new(
                "up",
                "is zero or parallel to the viewing direction (target − eye)",
            ));
        }
        Ok(Camera {
            eye,
            target,
            up,
            fov_y_deg,
        })
    }

    /// The default view of a mesh that comes without a camera: it looks at
    /// the centre `c` of the triangles' bounding box from `c + r·(0, 1, 2)`,
    /// in front (+z) and above, where `r` is half the box's diagonal (1 for
    /// a box of no size), with [`Camera::DEFAULT_UP`] and
    /// [`Camera::DEFAULT_FOV_Y_DEG`]. The eye is √5·r from the centre,
    /// beyond the 2r at which a 60° view holds the box's bounding sphere,
    /// so the whole mesh is in view (an interior is seen from outside: give
    /// it a camera of its own).
    ///
    /// # Errors
    /// A [`ValueError`] on `eye` when the eye would not be finite in single
    /// precision (a mesh near the coordinate limit).
    pub fn framing(triangles: &[Triangle]) -> Result<Camera, ValueError> {
        let (min, max) = bounds(triangles);
        let (centre, diagonal) = if min.cmple(max).all() {
            (0.5 * (min + max), (max - min).length())
        } else {
            (DVec3::ZERO, 0.0)
        };
        let r = if diagonal > 0.0 { 0.5 * diagonal } else { 1.0 };
        let eye = centre + r * DVec3::new(0.0, 1.0, 2.0);
        Camera::new(
            eye.to_array(),
            centre.to_array(),
            Camera::DEFAULT_UP,
            Camera::DEFAULT_FOV_Y_DEG,
        )
    }
}

impl Light {
    /// A point light, its position finite in single precision.
    ///
    /// # Errors
    /// A [`ValueError`] on `position`.
    pub fn point(position: [f64; 3]) -> Result<Light, ValueError> {
        Ok(Light::Point {
            position: single_precision("position", position)?,
        })
    }

    /// A quad light: every coordinate finite in single precision, and
    /// edges that span an area.
    ///
    /// # Errors
    /// A [`ValueError`] naming the first field that fails.
    pub fn quad(corner: [f64; 3], edge_u: [f64; 3], edge_v: [f64; 3]) -> Result<Light, ValueError> {
        let corner = single_precision("corner", corner)?;
        let edge_u = single_precision("edge_u", edge_u)?;
        let edge_v = single_precision("edge_v", edge_v)?;
        if dvec(edge_u).cross(dvec(edge_v)) == DVec3::ZERO {
            return Err(ValueError::new(
                "edge_v",
                "is zero or parallel to edge_u: the quad has no area",
            ));
        }
        Ok(Light::Quad {
            corner,
            edge_u,
            edge_v,
        })
    }
}

/// The bounding box of `triangles`, in f64 (empty: min above max).
fn bounds(triangles: &[Triangle]) -> (DVec3, DVec3) {
    let mut min = DVec3::INFINITY;
    let mut max = DVec3::NEG_INFINITY;
    for v in triangles.iter().flat_map(|t| t.v.iter()) {
        let v = DVec3::from(v.map(f64::from));
        min = min.min(v);
        max = max.max(v);
    }
    (min, max)
}

/// Validation with error construction in one place.
struct Checker<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Checker<'_> {
    fn invalid(&self, span: Option<Range<usize>>, field: &str, reason: impl Into<String>) -> SceneError {
        SceneError::Invalid {
            path: self.path.to_owned(),
            location: span.map(|s| Location::of_offset(self.text, s.start)),
            field: field.to_owned(),
            reason: reason.into(),
        }
    }

    fn camera(&self, camera: &CameraToml) -> Result<Camera, SceneError> {
        Camera::new(
            *camera.eye.get_ref(),
            *camera.target.get_ref(),
            *camera.up.get_ref(),
            *camera.fov_y_deg.get_ref(),
        )
        .map_err(|e| {
            let span = match e.field {
                "eye" => camera.eye.span(),
                "target" => camera.target.span(),
                "up" => camera.up.span(),
                _ => camera.fov_y_deg.span(),
            };
            self.invalid(Some(span), &format!("camera.{}", e.field), e.reason)
        })
    }

    fn light(&self, index: usize, light: &Spanned<LightToml>) -> Result<Light, SceneError> {
        let span = light.span();
        let light = light.get_ref();
        let kind = light.kind.get_ref();
        // `name` must be given for this kind.
        let need = |value: &Option<Spanned<[f64; 3]>>, name: &str| match value {
            Some(v) => Ok(*v.get_ref()),
            None => Err(self.invalid(
                Some(span.clone()),
                &format!("lights[{index}]"),
                format!("a {kind} light needs `{name}`"),
            )),
        };
        // `name` belongs to another kind; ignoring it would hide a mistake.
        let refuse = |value: &Option<Spanned<[f64; 3]>>, name: &str| match value {
            Some(v) => Err(self.invalid(
                Some(v.span()),
                &format!("lights[{index}].{name}"),
                format!("does not belong to a {kind} light"),
            )),
            None => Ok(()),
        };
        // A value the light's constructor refused, at its place in the file.
        let placed = |e: ValueError| {
            let value = match e.field {
                "position" => &light.position,
                "corner" => &light.corner,
                "edge_u" => &light.edge_u,
                _ => &light.edge_v,
            };
            self.invalid(
                value.as_ref().map(Spanned::span),
                &format!("lights[{index}].{}", e.field),
                e.reason,
            )
        };
        match kind.as_str() {
            "point" => {
                refuse(&light.corner, "corner")?;
                refuse(&light.edge_u, "edge_u")?;
                refuse(&light.edge_v, "edge_v")?;
                Light::point(need(&light.position, "position")?).map_err(placed)
            }
            "quad" => {
                refuse(&light.position, "position")?;
                let corner = need(&light.corner, "corner")?;
                let edge_u = need(&light.edge_u, "edge_u")?;
                let edge_v = need(&light.edge_v, "edge_v")?;
                Light::quad(corner, edge_u, edge_v).map_err(placed)
            }
            other => Err(self.invalid(
                Some(light.kind.span()),
                &format!("lights[{index}].kind"),
                format!("unknown light kind {other:?} (expected \"point\" or \"quad\")"),
            )),
        }
    }
}

fn dvec(v: [f64; 3]) -> DVec3 {
    DVec3::from_array(v)
}

impl SceneDescription {
    /// Parse and validate the text of a `scene.toml`; `path` is only used to
    /// name the file in errors.
    ///
    /// Checks: no unknown fields, a non-empty `mesh`, and where the camera
    /// and lights are given (they may be left out: only rendering needs
    /// them), every number finite, `0 < fov_y_deg < 180`, `eye ≠ target`,
    /// `up` not parallel to the view direction, at least one light in a
    /// `lights` list, light kinds `point` (with `position`) and `quad`
    /// (with `corner`, `edge_u`, `edge_v` spanning a non-zero area) only.
    ///
    /// # Errors
    /// [`SceneError::Syntax`], [`SceneError::Schema`] and
    /// [`SceneError::Invalid`], each with the line and column.
    pub fn parse(text: &str, path: impl AsRef<Path>) -> Result<SceneDescription, SceneError> {
        let path = path.as_ref();
        let located = |e: &toml::de::Error| e.span().map(|s| Location::of_offset(text, s.start));
        // Parse the bare syntax first, so a syntax error is told apart from a
        // well-formed file with the wrong fields.
        if let Err(e) = text.parse::<toml::Table>() {
            return Err(SceneError::Syntax {
                path: path.to_owned(),
                location: located(&e),
                message: e.message().trim_end().to_owned(),
            });
        }
        let file: SceneToml = toml::from_str(text).map_err(|e| SceneError::Schema {
            path: path.to_owned(),
            location: located(&e),
            message: e.message().trim_end().to_owned(),
        })?;
        let check = Checker { path, text };
        if file.mesh.get_ref().is_empty() {
            return Err(check.invalid(Some(file.mesh.span()), "mesh", "is empty"));
        }
        let camera = file.camera.as_ref().map(|c| check.camera(c)).transpose()?;
        let lights = match &file.lights {
            None => Vec::new(),
            Some(lights) if lights.get_ref().is_empty() => {
                return Err(check.invalid(
                    Some(lights.span()),
                    "lights",
                    "an empty list: give at least one [[lights]] table, or leave `lights` out",
                ))
            }
            Some(lights) => lights
                .get_ref()
                .iter()
                .enumerate()
                .map(|(i, light)| check.light(i, light))
                .collect::<Result<Vec<_>, _>>()?,
        };
        Ok(SceneDescription {
            mesh: PathBuf::from(file.mesh.into_inner()),
            camera,
            lights,
        })
    }
}

/// Hands an OBJ file to tobj one line at a time, counting lines (tobj's
/// errors carry no position) and checking each face's indices first: tobj
/// computes `index·3 + 2` for normals and texture coordinates without a
/// checked multiply, so a face index near `usize::MAX` (a relative index
/// reaching before the first element wraps there) would overflow inside it.
/// On a bad index the guard ends the input, so tobj sees nothing after it.
struct ObjLines<R> {
    inner: R,
    line: Vec<u8>,
    /// How much of `line` tobj has consumed.
    consumed: usize,
    /// Lines handed out so far.
    lines: usize,
    /// Positions, texture coordinates and normals defined so far.
    defined: [usize; 3],
    bad_index: Option<BadIndex>,
    /// The first line that is not UTF-8.
    not_utf8: Option<usize>,
}

/// A face index [`ObjLines`] refused.
struct BadIndex {
    line: usize,
    index: i64,
    kind: usize,
    defined: usize,
}

/// The OBJ element kinds a face vertex `v/vt/vn` refers to, in that order.
const OBJ_INDEX_KINDS: [&str; 3] = ["position", "texture coordinate", "normal"];

impl<R: BufRead> ObjLines<R> {
    fn new(inner: R) -> Self {
        ObjLines {
            inner,
            line: Vec::new(),
            consumed: 0,
            lines: 0,
            defined: [0; 3],
            bad_index: None,
            not_utf8: None,
        }
    }

    /// The line tobj last read (it reads a line, then parses it).
    fn current_line(&self) -> usize {
        self.lines.max(1)
    }

    /// Tally element definitions and check face indices on one line, split
    /// into words as tobj splits it.
    fn check(&mut self) {
        let Ok(text) = std::str::from_utf8(&self.line) else {
            self.not_utf8 = Some(self.lines);
            return;
        };
        let mut words = text.split_whitespace();
        match words.next() {
            Some("v") => self.defined[0] += 1,
            Some("vt") => self.defined[1] += 1,
            Some("vn") => self.defined[2] += 1,
            Some("f" | "l") => {
                for vertex in words {
                    for (kind, part) in vertex.split('/').enumerate().take(3) {
                        // What does not parse, tobj rejects itself.
                        let Ok(index) = part.parse::<i64>() else { continue };
                        let defined = self.defined[kind];
                        let fits = match index {
                            0 => false,
                            i if i < 0 => i.unsigned_abs() <= defined as u64,
                            i => i <= i64::from(u32::MAX),
                        };
                        if !fits {
                            self.bad_index = Some(BadIndex {
                                line: self.lines,
                                index,
                                kind,
                                defined,
                            });
                            return;
                        }
                    }
                }
            }
            _ => {}
        }
    }
}

impl<R: BufRead> Read for ObjLines<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let available = self.fill_buf()?;
        let n = available.len().min(buf.len());
        buf[..n].copy_from_slice(&available[..n]);
        self.consume(n);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for ObjLines<R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        if self.consumed == self.line.len() && self.bad_index.is_none() {
            self.line.clear();
            self.consumed = 0;
            if self.inner.read_until(b'\n', &mut self.line)? > 0 {
                self.lines += 1;
                // A UTF-8 byte-order mark, as some editors write, is not part
                // of the first line's text.
                if self.lines == 1 && self.line.starts_with(b"\xEF\xBB\xBF") {
                    self.line.drain(..3);
                }
                self.check();
                if self.bad_index.is_some() {
                    self.line.clear();
                }
            }
        }
        Ok(&self.line[self.consumed..])
    }

    fn consume(&mut self, amount: usize) {
        self.consumed = (self.consumed + amount).min(self.line.len());
    }
}

/// Parse an OBJ mesh into triangles, in file order.
///
/// Polygons are fan-triangulated `(v0, vk, vk+1)` (tobj's `triangulate`), the
/// groups and objects tobj splits the file into are concatenated in file
/// order, and materials are ignored (a missing `.mtl` is fine). Points and
/// lines, and faces of fewer than three vertices, are not surfaces and are
/// dropped. `path` names the file in errors.
///
/// # Errors
/// [`SceneError::Obj`] with the line tobj stopped at,
/// [`SceneError::ObjIndex`] for a face index no file can satisfy,
/// [`SceneError::EmptyMesh`], and the vertex checks of [`check_triangle`].
pub fn parse_obj(reader: impl BufRead, path: impl AsRef<Path>) -> Result<Vec<Triangle>, SceneError> {
    let path = path.as_ref();
    let mut reader = ObjLines::new(reader);
    let options = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // Materials play no part in shadow rays; never open the `.mtl`.
    let loaded = tobj::load_obj_buf(&mut reader, &options, |_| Ok(Default::default()));
    if let Some(line) = reader.not_utf8 {
        return Err(SceneError::ObjNotUtf8 {
            path: path.to_owned(),
            line,
        });
    }
    if let Some(bad) = reader.bad_index {
        return Err(SceneError::ObjIndex {
            path: path.to_owned(),
            line: bad.line,
            index: bad.index,
            kind: OBJ_INDEX_KINDS[bad.kind],
            defined: bad.defined,
        });
    }
    let models = match loaded {
        Ok((models, _materials)) => models,
        Err(error) => {
            let line = reader.current_line();
            let (problem, at_group_end) = ObjProblem::of(&error);
            let location = if at_group_end {
                ObjLocation::GroupEndingAt(line)
            } else {
                ObjLocation::Line(line)
            };
            return Err(SceneError::Obj {
                path: path.to_owned(),
                location,
                problem,
            });
        }
    };
    let mut triangles = Vec::with_capacity(models.iter().map(|m| m.mesh.indices.len() / 3).sum());
    for model in &models {
        let mesh = &model.mesh;
        // tobj has already checked every index against the positions.
        let vertex = |i: u32| {
            let i = i as usize * 3;
            [mesh.positions[i], mesh.positions[i + 1], mesh.positions[i + 2]]
        };
        for face in mesh.indices.chunks_exact(3) {
            let triangle = Triangle::new(vertex(face[0]), vertex(face[1]), vertex(face[2]));
            check_triangle(path, triangles.len(), &triangle)?;
            triangles.push(triangle);
        }
    }
    if triangles.is_empty() {
        return Err(SceneError::EmptyMesh {
            path: path.to_owned(),
        });
    }
    Ok(triangles)
}

/// The checks every mesh reader applies to each triangle it loads: no NaN
/// or infinite coordinate, none beyond ±[`MAX_COORDINATE`]. `triangle` is
/// its index in the loaded list, `path` the mesh file.
///
/// # Errors
/// [`SceneError::NonFiniteVertex`] and [`SceneError::VertexOutOfRange`],
/// naming the first offending vertex.
pub fn check_triangle(path: &Path, triangle: usize, t: &Triangle) -> Result<(), SceneError> {
    if let Some(&vertex) = t.v.iter().find(|v| !v.iter().all(|x| x.is_finite())) {
        return Err(SceneError::NonFiniteVertex {
            path: path.to_owned(),
            triangle,
            vertex,
        });
    }
    if let Some(&vertex) = t.v.iter().find(|v| v.iter().any(|x| x.abs() > MAX_COORDINATE)) {
        return Err(SceneError::VertexOutOfRange {
            path: path.to_owned(),
            triangle,
            vertex,
        });
    }
    Ok(())
}

/// Load an OBJ file (see [`parse_obj`]).
///
/// # Errors
/// [`SceneError::MeshRead`] when the file cannot be opened, and everything
/// [`parse_obj`] reports.
pub fn load_obj(path: impl AsRef<Path>) -> Result<Vec<Triangle>, SceneError> {
    let path = path.as_ref();
    let read_err = |source| SceneError::MeshRead {
        path: path.to_owned(),
        source,
    };
    crate::input::check_regular_file(path).map_err(read_err)?;
    let file = std::fs::File::open(path).map_err(read_err)?;
    parse_obj(BufReader::with_capacity(1 << 20, file), path)
}

/// The mesh formats srdh reads, told apart by the file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ ([`load_obj`]).
    Obj,
    /// glTF 2.0, `.gltf` (JSON) or `.glb` (binary) ([`crate::gltf::load_gltf`]).
    Gltf,
}

impl MeshFormat {
    /// The format of a mesh file named `path`: glTF for a `.gltf` or `.glb`
    /// extension (in any case), OBJ for anything else, as a `scene.toml`'s
    /// mesh has always been read.
    #[must_use]
    pub fn of(path: impl AsRef<Path>) -> MeshFormat {
        let extension = path.as_ref().extension().and_then(|e| e.to_str());
        match extension {
            Some(e) if e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb") => MeshFormat::Gltf,
            _ => MeshFormat::Obj,
        }
    }

    /// Whether `path` names a bare mesh rather than a `scene.toml`: its
    /// extension (in any case) is `obj`, `gltf` or `glb`.
    #[must_use]
    pub fn is_mesh(path: impl AsRef<Path>) -> bool {
        let extension = path.as_ref().extension().and_then(|e| e.to_str());
        extension.is_some_and(|e| ["obj", "gltf", "glb"].iter().any(|m| e.eq_ignore_ascii_case(m)))
    }
}

/// Load a mesh file's triangles: glTF or OBJ as [`MeshFormat::of`] says.
///
/// # Errors
/// What [`load_obj`] or [`crate::gltf::load_gltf`] reports.
pub fn load_mesh(path: impl AsRef<Path>) -> Result<Vec<Triangle>, SceneError> {
    let path = path.as_ref();
    match MeshFormat::of(path) {
        MeshFormat::Obj => load_obj(path),
        MeshFormat::Gltf => crate::gltf::load_gltf(path),
    }
}

/// A scene as a file gives it: the triangles every bake needs, and the
/// camera and lights that only rendering rays from it needs, which a
/// `scene.toml` may leave out and a bare mesh never has.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneFile {
    /// The file loaded: the `scene.toml`, or the bare mesh.
    pub path: PathBuf,
    /// Triangles in the order of the mesh.
    pub triangles: Vec<Triangle>,
    /// The camera, if the file gives one.
    pub camera: Option<Camera>,
    /// The lights, in file order (none if the file gives none).
    pub lights: Vec<Light>,
}

impl SceneFile {
    /// Load a `scene.toml` and the mesh it names (relative to the file's
    /// directory), or a bare mesh when `path` ends in `.obj`, `.gltf` or
    /// `.glb` ([`MeshFormat::is_mesh`]), which gives neither camera nor
    /// lights.
    ///
    /// # Errors
    /// [`SceneError::Read`] when the `scene.toml` cannot be read, and
    /// everything [`SceneDescription::parse`] and [`load_mesh`] report.
    pub fn load(path: impl AsRef<Path>) -> Result<SceneFile, SceneError> {
        let path = path.as_ref();
        if MeshFormat::is_mesh(path) {
            return Ok(SceneFile {
                path: path.to_owned(),
                triangles: load_mesh(path)?,
                camera: None,
                lights: Vec::new(),
            });
        }
        let read_err = |source| SceneError::Read {
            path: path.to_owned(),
            source,
        };
        crate::input::check_regular_file(path).map_err(read_err)?;
        let text = std::fs::read_to_string(path).map_err(read_err)?;
        let description = SceneDescription::parse(&text, path)?;
        SceneFile::with_mesh_file(path, description, path.parent().unwrap_or(Path::new("")))
    }

    /// A scene from the text of a `scene.toml`, whose mesh path is resolved
    /// against `base_dir`. Errors in the text name it `<scene.toml string>`.
    ///
    /// # Errors
    /// As [`SceneFile::load`], but never [`SceneError::Read`].
    pub fn from_toml_str(text: &str, base_dir: impl AsRef<Path>) -> Result<SceneFile, SceneError> {
        let name = Path::new(STRING_NAME);
        let description = SceneDescription::parse(text, name)?;
        SceneFile::with_mesh_file(name, description, base_dir.as_ref())
    }

    /// A scene from the texts of a `scene.toml` and of its OBJ mesh, touching
    /// no file (its `mesh` field must be present but is not used).
    ///
    /// # Errors
    /// As [`SceneDescription::parse`] and [`parse_obj`].
    pub fn from_toml_and_obj_str(toml_text: &str, obj_text: &str) -> Result<SceneFile, SceneError> {
        let description = SceneDescription::parse(toml_text, STRING_NAME)?;
        let triangles = parse_obj(obj_text.as_bytes(), "<OBJ string>")?;
        Ok(SceneFile {
            path: PathBuf::from(STRING_NAME),
            triangles,
            camera: description.camera,
            lights: description.lights,
        })
    }

    fn with_mesh_file(
        path: &Path,
        description: SceneDescription,
        base_dir: &Path,
    ) -> Result<SceneFile, SceneError> {
        let triangles = load_mesh(base_dir.join(&description.mesh))?;
        Ok(SceneFile {
            path: path.to_owned(),
            triangles,
            camera: description.camera,
            lights: description.lights,
        })
    }

    /// The scene to render rays from: the file's triangles, camera and
    /// lights.
    ///
    /// # Errors
    /// [`SceneError::NoCamera`] and [`SceneError::NoLights`], naming the
    /// file, when it gives no camera or no light.
    pub fn into_scene(self) -> Result<Scene, SceneError> {
        let Some(camera) = self.camera else {
            return Err(SceneError::NoCamera { path: self.path });
        };
        if self.lights.is_empty() {
            return Err(SceneError::NoLights { path: self.path });
        }
        Ok(Scene {
            triangles: self.triangles,
            camera,
            lights: self.lights,
        })
    }
}

impl Scene {
    /// Load a scene to render rays from: [`SceneFile::load`], which must
    /// give a camera and at least one light.
    ///
    /// # Errors
    /// Everything [`SceneFile::load`] and [`SceneFile::into_scene`] report.
    pub fn load(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
        SceneFile::load(path)?.into_scene()
    }

    /// A scene from the text of a `scene.toml`, whose mesh path is resolved
    /// against `base_dir`. Errors in the text name it `<scene.toml string>`.
    ///
    /// # Errors
    /// As [`Scene::load`], but never [`SceneError::Read`].
    pub fn from_toml_str(text: &str, base_dir: impl AsRef<Path>) -> Result<Scene, SceneError> {
        SceneFile::from_toml_str(text, base_dir)?.into_scene()
    }

    /// A scene from the texts of a `scene.toml` and of its OBJ mesh, touching
    /// no file (its `mesh` field must be present but is not used).
    ///
    /// # Errors
    /// As [`SceneFile::from_toml_and_obj_str`] and [`SceneFile::into_scene`].
    pub fn from_toml_and_obj_str(toml_text: &str, obj_text: &str) -> Result<Scene, SceneError> {
        SceneFile::from_toml_and_obj_str(toml_text, obj_text)?.into_scene()
    }

    /// The diagonal of the bounding box of the triangles (camera and lights
    /// not included): the `scale` that shadow ray origins are offset by
    /// (times `1e-4`). Zero for a scene without triangles.
    ///
    /// Computed in `f64` from the `f32` vertices, as the reference rays were.
    #[must_use]
    pub fn bounds_diagonal(&self) -> f64 {
        if self.triangles.is_empty() {
            return 0.0;
        }
        let (min, max) = bounds(&self.triangles);
        (0..3).map(|a| (max[a] - min[a]).powi(2)).sum::<f64>().sqrt()
    }
}

/// How errors name a `scene.toml` given as a string.
const STRING_NAME: &str = "<scene.toml string>";

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
mesh = "mesh.obj"
[camera]
eye = [0, 1, 3.5]
target = [0.0, 1.0, 0.0]
up = [0, 1, 0]
fov_y_deg = 40
[[lights]]
kind = "point"
position = [1.0, 2.0, 3.0]
[[lights]]
kind = "quad"
corner = [-0.25, 1.9, 0.25]
edge_u = [0.5, 0, 0]
edge_v = [0, 0, -0.5]
"#;

    const SQUARE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";

    fn parse(text: &str) -> Result<SceneDescription, SceneError> {
        SceneDescription::parse(text, Path::new("s.toml"))
    }

    /// `GOOD` with the line starting with `key` replaced (or removed if `with` is empty).
    fn edit(key: &str, with: &str) -> String {
        let mut done = false;
        let lines: Vec<&str> = GOOD
            .lines()
            .filter_map(|l| {
                if !done && l.starts_with(key) {
                    done = true;
                    (!with.is_empty()).then_some(with)
                } else {
                    Some(l)
                }
            })
            .collect();
        assert!(done, "no line starts with {key}");
        lines.join("\n")
    }

    fn invalid_field(text: &str) -> (String, Option<Location>, String) {
        match parse(text) {
            Err(SceneError::Invalid {
                field,
                location,
                reason,
                ..
            }) => (field, location, reason),
            other => panic!("expected Invalid, got {other:?}"),
        }
    }

    #[test]
    fn parses_a_description_with_integer_and_float_numbers() {
        let d = parse(GOOD).unwrap();
        assert_eq!(d.mesh, PathBuf::from("mesh.obj"));
        assert_eq!(
            d.camera,
            Some(Camera {
                eye: [0.0, 1.0, 3.5],
                target: [0.0, 1.0, 0.0],
                up: [0.0, 1.0, 0.0],
                fov_y_deg: 40.0
            })
        );
        assert_eq!(
            d.lights,
            [
                Light::Point {
                    position: [1.0, 2.0, 3.0]
                },
                Light::Quad {
                    corner: [-0.25, 1.9, 0.25],
                    edge_u: [0.5, 0.0, 0.0],
                    edge_v: [0.0, 0.0, -0.5]
                }
            ]
        );
    }

    #[test]
    fn syntax_errors_carry_the_parser_message_and_line() {
        let err = parse(&edit("fov_y_deg", "fov_y_deg = = 40")).unwrap_err();
        let SceneError::Syntax {
            location, message, ..
        } = &err
        else {
            panic!("{err:?}")
        };
        assert_eq!(location.map(|l| l.line), Some(7), "{err}");
        assert!(!message.is_empty());
        assert!(err.to_string().starts_with("s.toml:7:"), "{err}");
    }

    #[test]
    fn unknown_missing_and_mistyped_fields_are_schema_errors_with_a_line() {
        for (text, line, needle) in [
            (
                edit("mesh", "mesh = \"m.obj\"\nscale = 2"),
                3,
                "unknown field `scale`",
            ),
            (edit("up", "up = [0, 1, 0]\nroll = 0"), 7, "unknown field `roll`"),
            (
                edit("position", "position = [1, 2, 3]\ncolour = [1, 1, 1]"),
                11,
                "unknown field `colour`",
            ),
            (edit("up", ""), 3, "missing field `up`"),
            (edit("fov_y_deg", "fov_y_deg = \"wide\""), 7, "invalid type"),
            (edit("eye", "eye = [0, 1]"), 4, "expected an array of length 3"),
        ] {
            let err = parse(&text).unwrap_err();
            let SceneError::Schema {
                location, message, ..
            } = &err
            else {
                panic!("{text}: {err:?}")
            };
            assert!(message.contains(needle), "{err}");
            assert_eq!(location.map(|l| l.line), Some(line), "{err}");
        }
    }

    #[test]
    fn invalid_values_name_the_field_and_line() {
        for (key, with, field, line) in [
            ("eye", "eye = [0, inf, 3]", "camera.eye", 4),
            ("target", "target = [nan, 1, 0]", "camera.target", 5),
            ("target", "target = [1e39, 1, 0]", "camera.target", 5),
            ("target", "target = [0, 1, 3.5]", "camera.target", 5),
            ("up", "up = [0, 0, 2]", "camera.up", 6),
            ("up", "up = [0, 0, 0]", "camera.up", 6),
            ("fov_y_deg", "fov_y_deg = 0", "camera.fov_y_deg", 7),
            ("fov_y_deg", "fov_y_deg = 180", "camera.fov_y_deg", 7),
            ("fov_y_deg", "fov_y_deg = -30", "camera.fov_y_deg", 7),
            ("fov_y_deg", "fov_y_deg = nan", "camera.fov_y_deg", 7),
            ("kind = \"point\"", "kind = \"spot\"", "lights[0].kind", 9),
            ("position", "corner = [0, 0, 0]", "lights[0].corner", 10),
            ("position", "", "lights[0]", 8),
            ("edge_v", "edge_v = [1, 0, 0]", "lights[1].edge_v", 15),
            ("edge_u", "position = [0, 0, 0]", "lights[1].position", 14),
            ("mesh", "mesh = \"\"", "mesh", 2),
        ] {
            let (got_field, location, reason) = invalid_field(&edit(key, with));
            assert_eq!(got_field, field, "{with}: {reason}");
            assert_eq!(location.map(|l| l.line), Some(line), "{with}: {reason}");
        }
        let (_, _, reason) = invalid_field(&edit("kind = \"point\"", "kind = \"spot\""));
        assert!(reason.contains("unknown light kind \"spot\""), "{reason}");
    }

    #[test]
    fn camera_and_lights_may_be_left_out_but_a_light_list_is_not_empty() {
        let no_lights = GOOD.split("[[lights]]").next().unwrap();
        let d = parse(no_lights).unwrap();
        assert!(d.camera.is_some() && d.lights.is_empty());
        assert_eq!(invalid_field(&format!("lights = []\n{no_lights}")).0, "lights");
        let only_mesh = parse("mesh = \"m.glb\"\n").unwrap();
        assert_eq!(
            only_mesh,
            SceneDescription {
                mesh: PathBuf::from("m.glb"),
                camera: None,
                lights: Vec::new(),
            }
        );
        // Lights without a camera; a camera table without a field is still wrong.
        let lights_only = GOOD.replace("[camera]", "").replace("eye = [0, 1, 3.5]\n", "");
        let lights_only: String = lights_only
            .lines()
            .filter(|l| !["target", "up", "fov_y_deg"].iter().any(|k| l.starts_with(k)))
            .collect::<Vec<_>>()
            .join("\n");
        let d = parse(&lights_only).unwrap();
        assert!(d.camera.is_none() && d.lights.len() == 2, "{d:?}");
        assert!(matches!(parse(&edit("up", "")), Err(SceneError::Schema { .. })));
    }

    #[test]
    fn a_scene_renders_only_with_a_camera_and_a_light() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("m.obj"), SQUARE).unwrap();
        let toml_path = dir.path().join("scene.toml");
        std::fs::write(&toml_path, "mesh = \"m.obj\"\n").unwrap();
        let file = SceneFile::load(&toml_path).unwrap();
        assert_eq!(
            (file.triangles.len(), file.camera, file.lights.len()),
            (2, None, 0)
        );
        let err = file.into_scene().unwrap_err();
        assert!(
            matches!(&err, SceneError::NoCamera { path } if *path == toml_path),
            "{err}"
        );
        assert!(err.to_string().contains("gives no camera"), "{err}");
        let no_lights = GOOD
            .split("[[lights]]")
            .next()
            .unwrap()
            .replace("mesh.obj", "m.obj");
        std::fs::write(&toml_path, no_lights).unwrap();
        let err = Scene::load(&toml_path).unwrap_err();
        assert!(matches!(err, SceneError::NoLights { .. }), "{err}");
        // A bare mesh loads as a scene file of triangles alone.
        let file = SceneFile::load(dir.path().join("m.obj")).unwrap();
        assert_eq!(
            (file.triangles.len(), file.camera, file.lights.len()),
            (2, None, 0)
        );
        let err = Scene::load(dir.path().join("m.obj")).unwrap_err();
        assert!(matches!(err, SceneError::NoCamera { .. }), "{err}");
    }

    #[test]
    fn mesh_formats_follow_the_extension_and_anything_else_is_obj() {
        for (name, format, bare) in [
            ("a.obj", MeshFormat::Obj, true),
            ("a.OBJ", MeshFormat::Obj, true),
            ("a.gltf", MeshFormat::Gltf, true),
            ("dir/a.GLB", MeshFormat::Gltf, true),
            ("a.txt", MeshFormat::Obj, false),
            ("scene.toml", MeshFormat::Obj, false),
            ("glb", MeshFormat::Obj, false),
        ] {
            assert_eq!(MeshFormat::of(name), format, "{name}");
            assert_eq!(MeshFormat::is_mesh(name), bare, "{name}");
        }
    }

    #[test]
    fn cameras_and_lights_made_in_code_are_checked_as_the_file_checks_them() {
        let field = |r: Result<Camera, ValueError>| r.unwrap_err().field;
        let y = Camera::DEFAULT_UP;
        assert!(Camera::new([0.0, 0.0, 5.0], [0.0; 3], y, 60.0).is_ok());
        assert_eq!(field(Camera::new([0.0, f64::NAN, 5.0], [0.0; 3], y, 60.0)), "eye");
        assert_eq!(field(Camera::new([0.0; 3], [1e39, 0.0, 0.0], y, 60.0)), "target");
        assert_eq!(field(Camera::new([0.0; 3], [0.0; 3], y, 60.0)), "target");
        assert_eq!(field(Camera::new([0.0, 5.0, 0.0], [0.0; 3], y, 60.0)), "up");
        assert_eq!(
            field(Camera::new([0.0, 0.0, 5.0], [0.0; 3], y, 180.0)),
            "fov_y_deg"
        );
        assert!(Light::point([1.0, 2.0, 3.0]).is_ok());
        assert_eq!(
            Light::point([f64::INFINITY, 0.0, 0.0]).unwrap_err().field,
            "position"
        );
        let x = [1.0, 0.0, 0.0];
        assert!(Light::quad([0.0; 3], x, [0.0, 0.0, 1.0]).is_ok());
        let err = Light::quad([0.0; 3], x, [2.0, 0.0, 0.0]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "edge_v: is zero or parallel to edge_u: the quad has no area"
        );
    }

    #[test]
    fn the_default_view_looks_at_the_middle_of_the_mesh_from_in_front_and_above() {
        let tris = [
            Triangle::new([0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [4.0, 2.0, 0.0]),
            Triangle::new([0.0, 0.0, -4.0], [0.0, 2.0, -4.0], [4.0, 2.0, -4.0]),
        ];
        let c = Camera::framing(&tris).unwrap();
        // Box [0, 4] × [0, 2] × [-4, 0]: centre (2, 1, -2), half-diagonal 3.
        assert_eq!(c.target, [2.0, 1.0, -2.0]);
        assert_eq!(c.eye, [2.0, 4.0, 4.0]);
        assert_eq!(
            (c.up, c.fov_y_deg),
            (Camera::DEFAULT_UP, Camera::DEFAULT_FOV_Y_DEG)
        );
        // Every vertex is inside the view cone.
        let forward = (dvec(c.target) - dvec(c.eye)).normalize();
        let half = (c.fov_y_deg / 2.0).to_radians();
        for v in tris.iter().flat_map(|t| t.v) {
            let to = (DVec3::from(v.map(f64::from)) - dvec(c.eye)).normalize();
            assert!(to.dot(forward) > half.cos(), "{v:?}");
        }
        // A mesh of one point, and no mesh: a view of unit size.
        let point = [Triangle::new([1.0; 3], [1.0; 3], [1.0; 3])];
        assert_eq!(Camera::framing(&point).unwrap().eye, [1.0, 2.0, 3.0]);
        assert_eq!(Camera::framing(&[]).unwrap().target, [0.0; 3]);
        // Near the coordinate limit the eye would leave single precision.
        let far = [Triangle::new([-MAX_COORDINATE; 3], [MAX_COORDINATE; 3], [0.0; 3])];
        assert_eq!(Camera::framing(&far).unwrap_err().field, "eye");
    }

    #[test]
    fn obj_faces_come_out_in_file_order_fan_triangulated() {
        let obj = "\
mtllib missing.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 0 0
g first
usemtl a
f 1 2 3 4
f 2 5 3
o second
usemtl b
v 3 0 0
v 3 1 0
f 2/1 5/1 -2 -1 3
f -3 -2 -1
";
        let tris = parse_obj(obj.as_bytes(), Path::new("m.obj")).unwrap();
        let (a, b, c, d, e, f, g) = (
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [2.0, 0.0, 0.0],
            [3.0, 0.0, 0.0],
            [3.0, 1.0, 0.0],
        );
        let expected = [
            // Quad 1 2 3 4: (v0, v1, v2), (v0, v2, v3).
            [a, b, c],
            [a, c, d],
            [b, e, c],
            // Pentagon 2 5 6 7 3 (negative indices are relative): fanned from v0.
            [b, e, f],
            [b, f, g],
            [b, g, c],
            [e, f, g],
        ];
        assert_eq!(tris.iter().map(|t| t.v).collect::<Vec<_>>(), expected);
    }

    #[test]
    fn points_lines_and_short_faces_are_not_triangles() {
        let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\np 1\nl 1 2\nf 1 2\nf 1\nf 1 2 3\n";
        let tris = parse_obj(obj.as_bytes(), Path::new("m.obj")).unwrap();
        assert_eq!(tris.len(), 1);
        let err = parse_obj("v 0 0 0\nv 1 0 0\nl 1 2\n".as_bytes(), Path::new("m.obj")).unwrap_err();
        assert!(matches!(err, SceneError::EmptyMesh { .. }), "{err}");
        let err = parse_obj("# nothing\n".as_bytes(), Path::new("m.obj")).unwrap_err();
        assert_eq!(err.to_string(), "m.obj: the mesh has no triangles");
    }

    #[test]
    fn obj_errors_say_where() {
        let obj = |text: &str| parse_obj(text.as_bytes(), Path::new("m.obj")).unwrap_err();
        let err = obj("v 0 0 0\nv 1 0 0\nv 1 x 0\nf 1 2 3\n");
        assert!(
            matches!(
                err,
                SceneError::Obj {
                    location: ObjLocation::Line(3),
                    problem: ObjProblem::Position,
                    ..
                }
            ),
            "{err:?}"
        );
        assert_eq!(err.to_string(), "m.obj: line 3: position parse error");
        // Not text: say so, not "read error".
        let err = parse_obj(
            &b"v 0 0 0\nv 1 0 0\nv 0 1 \xff\xfe\nf 1 2 3\n"[..],
            Path::new("m.obj"),
        )
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "m.obj: line 3: not UTF-8 text (is it an OBJ file?)"
        );
        // A UTF-8 byte-order mark before the first line is skipped.
        let bom = parse_obj(
            &b"\xEF\xBB\xBFv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"[..],
            Path::new("m.obj"),
        );
        assert_eq!(bom.unwrap().len(), 1);
        // A directory as the mesh.
        let dir = tempfile::tempdir().unwrap();
        let err = load_obj(dir.path()).unwrap_err();
        assert!(
            err.to_string().ends_with("it is a directory, not a file"),
            "{err}"
        );
        // The last line, without a newline.
        let err = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x");
        assert!(
            matches!(
                err,
                SceneError::Obj {
                    location: ObjLocation::Line(4),
                    ..
                }
            ),
            "{err:?}"
        );
        // tobj finds an out-of-range index only when it closes the group.
        let err = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\nf 1 2 3\ng next\nf 1 2 3\n");
        assert!(
            matches!(
                err,
                SceneError::Obj {
                    location: ObjLocation::GroupEndingAt(6),
                    problem: ObjProblem::FaceVertexOutOfBounds,
                    ..
                }
            ),
            "{err:?}"
        );
        let err = obj("v 0 0 0\nf 0 0 0\n");
        assert!(
            matches!(
                err,
                SceneError::ObjIndex {
                    line: 2,
                    index: 0,
                    ..
                }
            ),
            "{err:?}"
        );
        let err = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv inf 0 0\nf 1 2 3\nf 1 2 4\n");
        assert!(
            matches!(err, SceneError::NonFiniteVertex { triangle: 1, .. }),
            "{err:?}"
        );
        // Finite but beyond ±f32::MAX/2, where differences overflow; the
        // limit itself loads.
        let err = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv -3.4e38 0 0\nf 1 2 3\nf 1 2 4\n");
        assert!(
            matches!(
                err,
                SceneError::VertexOutOfRange {
                    triangle: 1,
                    vertex: [x, 0.0, 0.0],
                    ..
                } if x == -3.4e38
            ),
            "{err:?}"
        );
        assert!(err.to_string().contains("beyond ±1.7014117e38"), "{err}");
        let limit = format!("v 0 0 0\nv {MAX_COORDINATE:e} 0 0\nv 0 1 0\nf 1 2 3\n");
        assert!(parse_obj(limit.as_bytes(), Path::new("m.obj")).is_ok());
        // Not UTF-8.
        let err = parse_obj(&b"v 0 0 0\n\xff\n"[..], Path::new("m.obj")).unwrap_err();
        assert!(matches!(err, SceneError::ObjNotUtf8 { line: 2, .. }), "{err:?}");
    }

    #[test]
    fn face_indices_tobj_would_overflow_on_are_errors_naming_the_line() {
        let obj = |text: &str| parse_obj(text.as_bytes(), Path::new("m.obj"));
        let head = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvt 0 0\n";
        // Relative indices that stay in range are fine.
        assert_eq!(
            obj(&format!("{head}f -3/-1/-1 -2/-1/-1 -1/-1/-1\n"))
                .unwrap()
                .len(),
            1
        );
        // The fuzzer's find: a relative normal index before the first normal.
        let err = obj(&format!("{head}f -3//1 -2//-11 -1//1\n")).unwrap_err();
        assert_eq!(
            err.to_string(),
            "m.obj: line 6: face index -11 refers to no normal (1 defined so far)"
        );
        for face in [
            "f 1/-2 2/1 3/1",
            "f 1//9223372036854775807 2//1 3//1",
            "f 1/4294967296 2/1 3/1",
            "f -4 -3 -2",
        ] {
            let err = obj(&format!("{head}{face}\n")).unwrap_err();
            assert!(
                matches!(err, SceneError::ObjIndex { line: 6, .. }),
                "{face}: {err:?}"
            );
        }
        // A vertex without a position index is tobj's own (checked) error.
        let err = obj(&format!("{head}f //1 2//1 3//1\n")).unwrap_err();
        assert!(matches!(err, SceneError::Obj { .. }), "{err:?}");
        // Nothing after the bad line reaches tobj.
        let err = obj(&format!("{head}f 1//-5 2//1 3//1\nv oops\n")).unwrap_err();
        assert!(matches!(err, SceneError::ObjIndex { .. }), "{err:?}");
    }

    #[test]
    fn loads_files_relative_to_the_description() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("meshes")).unwrap();
        std::fs::write(dir.path().join("meshes/sq.obj"), SQUARE).unwrap();
        let toml_path = dir.path().join("scene.toml");
        std::fs::write(&toml_path, edit("mesh", "mesh = \"meshes/sq.obj\"")).unwrap();
        let scene = Scene::load(&toml_path).unwrap();
        assert_eq!(scene.triangles.len(), 2);
        assert_eq!(scene.lights.len(), 2);
        assert_eq!(scene.bounds_diagonal(), 2f64.sqrt());
        let text = std::fs::read_to_string(&toml_path).unwrap();
        assert_eq!(Scene::from_toml_str(&text, dir.path()).unwrap(), scene);
        assert_eq!(Scene::from_toml_and_obj_str(&text, SQUARE).unwrap(), scene);

        // Missing mesh, missing description; both name the file.
        std::fs::write(&toml_path, GOOD).unwrap();
        let err = Scene::load(&toml_path).unwrap_err();
        assert!(matches!(err, SceneError::MeshRead { .. }), "{err:?}");
        assert!(err.to_string().contains("mesh.obj"), "{err}");
        let err = Scene::load(dir.path().join("nope.toml")).unwrap_err();
        assert!(matches!(err, SceneError::Read { .. }), "{err:?}");
        assert!(err.to_string().contains("nope.toml"), "{err}");
        // Errors in the description name it.
        std::fs::write(&toml_path, "mesh = 3").unwrap();
        let err = Scene::load(&toml_path).unwrap_err();
        assert!(
            err.to_string()
                .starts_with(&format!("{}:1:", toml_path.display())),
            "{err}"
        );
    }
}

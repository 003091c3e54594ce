//! Scenes: triangles, a camera and lights, as `scene.toml` describes them
//! (`FORMATS.md` in the shared data fixes the format), and the meshes they
//! name: OBJ here, glTF in [`crate::scene::gltf`] (also at [`crate::gltf`]).
//!
//! [`SceneFile`] and [`Scene`] are the public face; the `scene.toml` model
//! and its checks, the OBJ loader and the errors are submodules, their
//! items re-exported here.

mod description;
mod error;
pub mod gltf;
mod obj;
#[cfg(test)]
mod tests;

pub use description::{Camera, Light, SceneDescription, ValueError};
pub use error::{Location, ObjLocation, ObjProblem, SceneError};
pub use obj::{load_obj, parse_obj};

use glam::DVec3;
use srdh_core::Triangle;
use std::path::{Path, PathBuf};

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

/// The largest coordinate magnitude a scene's vertices may have: two
/// points within ±`MAX_COORDINATE` differ by at most `f32::MAX`, so no
/// vertex − origin difference of the box or triangle test overflows for
/// rays from within the same range.
pub const MAX_COORDINATE: f32 = f32::MAX / 2.0;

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
        MeshFormat::Gltf => crate::scene::gltf::load_gltf(path),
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

/// How errors name a `scene.toml` given as a string.
const STRING_NAME: &str = "<scene.toml string>";

//! The `scene.toml` model: the mesh it names, its camera and its lights,
//! each value checked where the file gives it.

use super::{bounds, Location, SceneError};
use glam::DVec3;
use serde::Deserialize;
use srdh_core::Triangle;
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

pub(super) fn dvec(v: [f64; 3]) -> DVec3 {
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

//! The three-stage bake, as one call: what `srdh bake --method` runs and what
//! the benchmark composes stage by stage.

/// The configuration, re-exported where it used to be defined.
pub use crate::config::{BakeConfig, Method, Preset};
/// The build's errors, re-exported where they used to be defined.
pub use crate::error::{BuildError, IndexError};
/// The triangles of an indexed mesh, re-exported where they used to be defined.
pub use crate::input::indexed_triangles;
use crate::provenance::{of_bake, Training};
use crate::raygen::shadow_rays;
/// The stage times, re-exported where they used to be defined.
pub use crate::report::BakeTimes;
use crate::sah::build_sah;
use crate::scene::Scene;
use crate::stages::trained_stages;
/// The shared stages, re-exported where they used to be defined.
pub use crate::stages::{finish_wide, ordered, srdh_stage};
use crate::tree::Bvh;
use srdh_core::{Hit, Ray, Triangle};
use std::time::Instant;

/// Bake `scene` with `config`: the SAH tree, and for the ray-driven methods
/// the training render and its all-hits trace ([`Method::Auto`]: see
/// [`crate::auto`]). The tree's provenance records the bake
/// ([`crate::provenance`]).
///
/// # Errors
/// A failed build or a conflicting configuration ([`BakeConfig::check`]).
pub fn bake(scene: &Scene, config: &BakeConfig) -> Result<Bvh, BuildError> {
    bake_timed(scene, config).map(|(bvh, _)| bvh)
}

/// [`bake`], also timing each stage.
///
/// # Errors
/// A failed build or a conflicting configuration.
pub fn bake_timed(scene: &Scene, config: &BakeConfig) -> Result<(Bvh, BakeTimes), BuildError> {
    config.check()?;
    if config.method == Method::Auto {
        let (bvh, mut times, report) = crate::auto::bake_scene(scene, config)?;
        times.auto = Some(report);
        return Ok((bvh, times));
    }
    let (sah, mut times) = sah_stage(&scene.triangles, config)?;
    let (mut bvh, times, training) = if config.method == Method::Sah {
        (sah, times, Training::None)
    } else {
        let start = Instant::now();
        let rays = shadow_rays(scene, &sah.view(), config.train_res, config.train_seed);
        times.train_rays_s = start.elapsed().as_secs_f64();
        let (bvh, times) = trained_stages(&scene.triangles, &sah, &rays, config, &|_| true, times)?;
        let training = Training::PreRender {
            res: config.train_res,
            seed: config.train_seed,
        };
        (bvh, times, training)
    };
    bvh.set_provenance(of_bake(config, &times, None, training));
    Ok((bvh, times))
}

/// Bake `triangles` with `config`, trained on `rays` instead of a
/// pre-render: a renderer's own representative shadow rays (origin, then
/// `direction` scaled so that `t` runs over the segment, as in a `*.rays`
/// file), for a scene `srdh` has no camera or lights of. `config`'s
/// `train_res` and `train_seed` are not read, nor `rays` by [`Method::Sah`];
/// [`Method::Auto`] sets part of them apart to validate on
/// ([`crate::auto::auto_from_rays`]). The same rays give the same tree as
/// [`bake`] trained on them.
///
/// ```
/// use srdh_build::bake::{bake_with_rays, BakeConfig};
/// use srdh_core::{occluded, Ray, Triangle};
/// // A floor, and above it a panel that shadows its middle from the light.
/// let triangles = [
///     Triangle::new([-4.0, 0.0, -4.0], [4.0, 0.0, -4.0], [4.0, 0.0, 4.0]),
///     Triangle::new([-4.0, 0.0, -4.0], [4.0, 0.0, 4.0], [-4.0, 0.0, 4.0]),
///     Triangle::new([-1.0, 2.0, -1.0], [1.0, 2.0, -1.0], [0.0, 2.0, 1.0]),
/// ];
/// let light = [0.0f32, 5.0, 0.0];
/// // The renderer's shadow rays: from floor points to the light.
/// let rays: Vec<Ray> = (0..64)
///     .map(|i| {
///         let origin = [(i % 8) as f32 - 3.5, 1e-3, (i / 8) as f32 - 3.5];
///         let to_light = [light[0] - origin[0], light[1] - origin[1], light[2] - origin[2]];
///         Ray::new(origin, to_light, 0.0, 1.0 - 1e-4)
///     })
///     .collect();
/// let bvh = bake_with_rays(&triangles, &rays, &BakeConfig::default())?;
/// // Under the panel's middle the light is blocked; at a corner it is not.
/// let up = |x: f32, z: f32| Ray::new([x, 1e-3, z], [-x, 5.0, -z], 0.0, 1.0 - 1e-4);
/// assert!(occluded(&bvh.view(), &up(0.1, 0.1)));
/// assert!(!occluded(&bvh.view(), &up(3.5, 3.5)));
/// # Ok::<(), srdh_build::Error>(())
/// ```
///
/// # Errors
/// A failed build.
pub fn bake_with_rays(triangles: &[Triangle], rays: &[Ray], config: &BakeConfig) -> Result<Bvh, BuildError> {
    bake_with_rays_timed(triangles, rays, config).map(|(bvh, _)| bvh)
}

/// [`bake_with_rays`] for an indexed mesh, as a renderer or glTF holds it:
/// `positions` and, per triangle, three indices into them
/// ([`indexed_triangles`]). The blob's triangles are in `indices` order
/// (their input index is the position in `indices`).
///
/// ```
/// use srdh_build::{bake_indexed, BakeConfig};
/// use srdh_core::{occluded, Ray};
/// // A unit square at z = 1, two triangles sharing an edge.
/// let positions = [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]];
/// let indices = [[0, 1, 2], [0, 2, 3]];
/// let rays: Vec<Ray> = (0..16)
///     .map(|i| Ray::new([(i % 4) as f32 * 0.3, (i / 4) as f32 * 0.3, 0.0], [0.0, 0.0, 2.0], 0.0, 1.0))
///     .collect();
/// let bvh = bake_indexed(&positions, &indices, &rays, &BakeConfig::default())?;
/// assert!(occluded(&bvh.view(), &rays[5]));
/// // An index past the last position is an error naming the triangle.
/// let err = bake_indexed(&positions, &[[0, 1, 4]], &rays, &BakeConfig::default()).unwrap_err();
/// assert_eq!(err.to_string(), "triangle 0 (0-based) refers to position 4, and there are 4");
/// # Ok::<(), srdh_build::Error>(())
/// ```
///
/// # Errors
/// [`BuildError::Index`], and what [`bake_with_rays`] reports.
pub fn bake_indexed(
    positions: &[impl Copy + Into<[f32; 3]>],
    indices: &[impl Copy + Into<[u32; 3]>],
    rays: &[Ray],
    config: &BakeConfig,
) -> Result<Bvh, BuildError> {
    bake_with_rays(&indexed_triangles(positions, indices)?, rays, config)
}

/// [`bake_with_rays`], also timing each stage.
///
/// # Errors
/// A failed build or a conflicting configuration.
pub fn bake_with_rays_timed(
    triangles: &[Triangle],
    rays: &[Ray],
    config: &BakeConfig,
) -> Result<(Bvh, BakeTimes), BuildError> {
    config.check()?;
    if config.method == Method::Auto {
        let (bvh, mut times, report) = crate::auto::bake_rays(triangles, rays, None, config)?;
        times.auto = Some(report);
        return Ok((bvh, times));
    }
    let (sah, times) = sah_stage(triangles, config)?;
    let (mut bvh, times, training) = if config.method == Method::Sah {
        (sah, times, Training::None)
    } else {
        let (bvh, times) = trained_stages(triangles, &sah, rays, config, &|_| true, times)?;
        (bvh, times, Training::Given)
    };
    bvh.set_provenance(of_bake(config, &times, None, training));
    Ok((bvh, times))
}

/// [`bake_with_rays`] for a scene traced with an occlusion filter
/// ([`srdh_core::occluded_filtered`]; a hit's primitive id is its position
/// in `triangles`): the training rays' hits that `filter` rejects are not
/// recorded (stage 2), so the SRDH build, the kernel choice and the
/// fallback's pricing see those triangles as transparent to those rays,
/// and shape the tree for the traversal the filter makes. For a filter
/// that is a function of its [`Hit`], this prices exactly the filtered
/// traversal of the binary tree. The wide nodes' openings and orders are
/// still chosen from the unfiltered traversal. Answers do not depend on
/// it: any blob answers any filter.
///
/// # Errors
/// A failed build.
pub fn bake_with_rays_filtered(
    triangles: &[Triangle],
    rays: &[Ray],
    config: &BakeConfig,
    filter: &(dyn Fn(Hit) -> bool + Sync),
) -> Result<Bvh, BuildError> {
    let (sah, times) = sah_stage(triangles, config)?;
    let (mut bvh, times, training) = if config.method == Method::Sah {
        (sah, times, Training::None)
    } else {
        let (bvh, times) = trained_stages(triangles, &sah, rays, config, filter, times)?;
        (bvh, times, Training::Given)
    };
    bvh.set_provenance(of_bake(config, &times, None, training));
    Ok(bvh)
}

/// Stage 1, timed.
fn sah_stage(triangles: &[Triangle], config: &BakeConfig) -> Result<(Bvh, BakeTimes), BuildError> {
    let start = Instant::now();
    let sah = build_sah(triangles, &config.srdh.sah)?;
    let times = BakeTimes {
        sah_s: start.elapsed().as_secs_f64(),
        ..BakeTimes::default()
    };
    Ok((sah, times))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Camera, Light};
    use srdh_core::Triangle;

    #[test]
    fn every_method_bakes_empty_and_degenerate_scenes() {
        let camera = Camera {
            eye: [0.0, 0.0, 5.0],
            target: [0.0; 3],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 60.0,
        };
        let lights = vec![Light::Point {
            position: [0.0, 3.0, 0.0],
        }];
        let sliver = Triangle::new([0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]);
        for triangles in [vec![], vec![sliver; 3]] {
            let scene = Scene {
                triangles,
                camera,
                lights: lights.clone(),
            };
            for method in Method::ALL {
                let bvh = bake(
                    &scene,
                    &BakeConfig {
                        method,
                        ..BakeConfig::default()
                    },
                )
                .unwrap();
                assert_eq!(bvh.triangles().len(), scene.triangles.len(), "{method:?}");
            }
        }
    }
}

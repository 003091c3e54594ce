//! The numbers behind `srdh render`'s picture: per pixel, the share of its
//! shadow rays that reach their light, and for each tree, the box and
//! triangle tests that the pixel's shadow rays cost in it.
//!
//! The per-pixel costs are [`srdh_core::occluded_counted`]'s counts, summed over the
//! pixel's rays, so they add up to exactly what `srdh trace` counts on the
//! same rays ([`crate::eval::count`]): the picture is the data.

use crate::eval::{count_ray, Counts};
use rayon::prelude::*;
use srdh_build::raygen::PixelRays;
use srdh_core::{BvhView, TraversalStats, WideStats};

/// The largest N of an N×N render: a picture, not a ray set, so a few
/// thousand pixels a side is plenty, and its per-pixel arrays stay small.
pub const MAX_RENDER_RES: u32 = 4096;

/// One tree's cost, per pixel and in total.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TreeCost {
    /// Box plus triangle tests of each pixel's shadow rays, row-major
    /// (`py·N + px`); 0 where the primary ray misses.
    pub per_pixel: Vec<u64>,
    /// The totals over every ray, as [`crate::eval::count`] gives them.
    pub counts: Counts,
}

impl TreeCost {
    /// Box plus triangle tests per ray.
    #[must_use]
    pub fn cost_per_ray(&self) -> f64 {
        self.counts.cost_per_ray()
    }
}

/// What the picture shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Render {
    /// The image is `resolution`×`resolution`.
    pub resolution: u32,
    /// Per pixel (row-major), the fraction of its shadow rays that reach
    /// their light; `None` where the primary ray misses the scene.
    pub lit: Vec<Option<f32>>,
    /// Per tree, in the order given.
    pub trees: Vec<TreeCost>,
}

/// Why a render could not be made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// The resolution is above [`MAX_RENDER_RES`] or is zero.
    #[error("a render is 1 to {MAX_RENDER_RES} pixels wide, not {0}")]
    Resolution(u32),
    /// A tree holds another number of triangles than the rays' scene.
    #[error("tree {tree} holds {found} triangles and the scene {expected}: is it a bake of another scene?")]
    TriangleCount {
        /// Which tree (0-based, in the order given).
        tree: usize,
        /// Its triangles.
        found: usize,
        /// The scene's.
        expected: usize,
    },
    /// A tree answers rays differently from the tree the rays were made with.
    #[error(
        "tree {tree} answers {differing} of {rays} shadow rays differently from the scene's own tree: is it a bake of another scene?"
    )]
    AnswersDiffer {
        /// Which tree (0-based).
        tree: usize,
        /// Rays answered differently.
        differing: u64,
        /// Rays traced.
        rays: u64,
    },
    /// A ray's pixel lies outside the image (rays of another resolution).
    #[error("a shadow ray belongs to pixel {pixel}, outside a {resolution}×{resolution} image")]
    PixelOutside {
        /// The pixel.
        pixel: u64,
        /// The image's side.
        resolution: u32,
    },
}

/// Trace `rays` through `reference` (the tree they were made with, over the
/// scene's triangles) for the shadows, and through each of `trees` for its
/// cost, summing each ray's counts into its pixel.
///
/// # Errors
/// A resolution outside `1..=MAX_RENDER_RES`, a ray of a pixel outside the
/// image, or a tree of other triangles: another count, or other answers.
pub fn render(
    reference: &BvhView<'_>,
    rays: &PixelRays,
    trees: &[BvhView<'_>],
) -> Result<Render, RenderError> {
    let n = rays.resolution;
    if n == 0 || n > MAX_RENDER_RES {
        return Err(RenderError::Resolution(n));
    }
    let pixels = (n as usize).pow(2);
    if let Some(&pixel) = rays.pixels.iter().find(|&&p| p >= pixels as u64) {
        return Err(RenderError::PixelOutside { pixel, resolution: n });
    }
    let expected = reference.triangles().len();
    for (tree, view) in trees.iter().enumerate() {
        let found = view.triangles().len();
        if found != expected {
            return Err(RenderError::TriangleCount {
                tree,
                found,
                expected,
            });
        }
    }
    let trace = |view: &BvhView<'_>| -> Vec<(bool, TraversalStats, WideStats)> {
        rays.rays.par_iter().map(|r| count_ray(view, r)).collect()
    };
    let answers = trace(reference);
    let mut reached = vec![0u32; pixels];
    let mut shot = vec![0u32; pixels];
    for (&pixel, &(hit, _, _)) in rays.pixels.iter().zip(&answers) {
        shot[pixel as usize] += 1;
        reached[pixel as usize] += u32::from(!hit);
    }
    let lit = shot
        .iter()
        .zip(&reached)
        .map(|(&s, &r)| (s > 0).then(|| r as f32 / s as f32))
        .collect();
    let mut costs = Vec::with_capacity(trees.len());
    for (tree, view) in trees.iter().enumerate() {
        let traced = trace(view);
        let mut per_pixel = vec![0u64; pixels];
        let mut counts = Counts {
            rays: rays.rays.len() as u64,
            ..Counts::default()
        };
        let mut differing = 0;
        for ((&pixel, &(hit, stats, wide)), &(want, _, _)) in rays.pixels.iter().zip(&traced).zip(&answers) {
            per_pixel[pixel as usize] += stats.nodes + stats.triangles;
            counts.occluded += u64::from(hit);
            counts.stats += stats;
            counts.wide += wide;
            differing += u64::from(hit != want);
        }
        if differing > 0 {
            return Err(RenderError::AnswersDiffer {
                tree,
                differing,
                rays: counts.rays,
            });
        }
        costs.push(TreeCost { per_pixel, counts });
    }
    Ok(Render {
        resolution: n,
        lit,
        trees: costs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::count;
    use srdh_build::raygen::shadow_rays_with_pixels;
    use srdh_build::sah::{build_sah, SahConfig};
    use srdh_build::scene::{Camera, Light, Scene};
    use srdh_core::{Kernel, Triangle};

    /// A floor, a floating panel that shadows part of it, and a wall; two
    /// lights, seen at an angle so that some pixels miss.
    fn quads() -> Scene {
        let quad = |a: [f32; 3], b: [f32; 3], c: [f32; 3], d: [f32; 3]| {
            [Triangle::new(a, b, c), Triangle::new(a, c, d)]
        };
        let mut triangles = Vec::new();
        triangles.extend(quad(
            [-2.0, 0.0, -2.0],
            [2.0, 0.0, -2.0],
            [2.0, 0.0, 2.0],
            [-2.0, 0.0, 2.0],
        ));
        triangles.extend(quad(
            [-0.6, 1.0, -0.6],
            [0.6, 1.0, -0.6],
            [0.6, 1.0, 0.6],
            [-0.6, 1.0, 0.6],
        ));
        triangles.extend(quad(
            [-2.0, 0.0, -2.0],
            [-2.0, 2.0, -2.0],
            [2.0, 2.0, -2.0],
            [2.0, 0.0, -2.0],
        ));
        Scene {
            triangles,
            camera: Camera {
                eye: [0.5, 3.0, 4.5],
                target: [0.0, 0.3, 0.0],
                up: [0.0, 1.0, 0.0],
                fov_y_deg: 60.0,
            },
            lights: vec![
                Light::Point {
                    position: [0.2, 3.0, 0.1],
                },
                Light::Quad {
                    corner: [-1.0, 2.5, 0.5],
                    edge_u: [0.5, 0.0, 0.0],
                    edge_v: [0.0, 0.0, 0.5],
                },
            ],
        }
    }

    /// The picture's per-pixel costs add up, pixel by pixel and in total, to
    /// the counted traversal of the same rays (what `srdh trace` prints).
    #[test]
    fn per_pixel_costs_sum_to_the_traced_counts() {
        let scene = quads();
        let sah = build_sah(&scene.triangles, &SahConfig::default()).unwrap();
        let mut other = sah.clone();
        other.set_kernels(|_, _| Kernel::BackToFront);
        let rays = shadow_rays_with_pixels(&scene, &sah.view(), 24, 0);
        let picture = render(&sah.view(), &rays, &[sah.view(), other.view()]).unwrap();
        let n = 24 * 24;
        assert_eq!(picture.lit.len(), n);
        let misses = picture.lit.iter().filter(|l| l.is_none()).count();
        assert!(misses > 0 && misses < n, "{misses} of {n} pixels miss");
        for (cost, view) in picture.trees.iter().zip([sah.view(), other.view()]) {
            let (counts, answers) = count(&view, &rays.rays);
            assert_eq!(cost.counts, counts);
            let total: u64 = cost.per_pixel.iter().sum();
            assert_eq!(total, counts.stats.nodes + counts.stats.triangles);
            // Pixel by pixel, from the rays that name it.
            for pixel in 0..n as u64 {
                let own: Vec<usize> = (0..rays.rays.len())
                    .filter(|&k| rays.pixels[k] == pixel)
                    .collect();
                let sum: u64 = own
                    .iter()
                    .map(|&k| {
                        let (_, s) = srdh_core::occluded_counted(&view, &rays.rays[k]);
                        s.nodes + s.triangles
                    })
                    .sum();
                assert_eq!(cost.per_pixel[pixel as usize], sum, "pixel {pixel}");
                let lit = picture.lit[pixel as usize];
                if own.is_empty() {
                    assert_eq!(lit, None);
                } else {
                    let reach = own.iter().filter(|&&k| !answers[k]).count();
                    assert_eq!(lit, Some(reach as f32 / own.len() as f32), "pixel {pixel}");
                }
            }
        }
        // The panel shadows some of what the camera sees, and not all of it.
        let lit: Vec<f32> = picture.lit.iter().flatten().copied().collect();
        assert!(lit.contains(&0.0) && lit.contains(&1.0), "{lit:?}");
    }

    #[test]
    fn a_tree_of_other_triangles_is_refused() {
        let scene = quads();
        let sah = build_sah(&scene.triangles, &SahConfig::default()).unwrap();
        let rays = shadow_rays_with_pixels(&scene, &sah.view(), 12, 0);
        let fewer = build_sah(&scene.triangles[..4], &SahConfig::default()).unwrap();
        assert_eq!(
            render(&sah.view(), &rays, &[sah.view(), fewer.view()]),
            Err(RenderError::TriangleCount {
                tree: 1,
                found: 4,
                expected: 6
            })
        );
        // As many triangles, but without the panel: other answers.
        let mut moved = scene.triangles.clone();
        for t in &mut moved[2..4] {
            for v in &mut t.v {
                v[1] = -5.0;
            }
        }
        let elsewhere = build_sah(&moved, &SahConfig::default()).unwrap();
        assert!(matches!(
            render(&sah.view(), &rays, &[elsewhere.view()]),
            Err(RenderError::AnswersDiffer { tree: 0, .. })
        ));
        let mut wrong = rays.clone();
        wrong.resolution = 2;
        assert!(matches!(
            render(&sah.view(), &wrong, &[]),
            Err(RenderError::PixelOutside { resolution: 2, .. })
        ));
        assert_eq!(
            render(&sah.view(), &PixelRays::default(), &[]),
            Err(RenderError::Resolution(0))
        );
    }
}

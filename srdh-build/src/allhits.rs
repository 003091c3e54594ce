//! Stage 2: trace the representative rays through the stage-1 tree and
//! record *every* triangle each one hits, not just the first.

use crate::tree::Bvh;
use rayon::prelude::*;
use srdh_core::visit::{traverse, LeftFirst, Step};
use srdh_core::{Hit, PreparedRay, Ray};

/// Every hit of every ray, compactly: ray `i` hits the input triangles
/// `triangles[offsets[i] .. offsets[i + 1]]`, in ascending order.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct AllHits {
    offsets: Vec<usize>,
    triangles: Vec<u32>,
    /// Triangles of the traced tree: every id is below it.
    triangle_count: usize,
}

impl Bvh {
    /// Within every leaf, put the triangles that `hits` records most often
    /// first, and among equals the larger first (see
    /// [`doubled_area`](crate::tree::doubled_area); stable otherwise). Only
    /// the order inside leaves changes, so the tree, its boxes and its
    /// answers stay as they are; an any-hit query then meets the frequent
    /// occluder of a leaf first.
    pub fn order_leaves_by_hits(&mut self, hits: &AllHits) {
        let mut count = vec![0u32; self.source_index().len()];
        for ray in 0..hits.ray_count() {
            for &t in hits.hits(ray) {
                if let Some(c) = count.get_mut(t as usize) {
                    *c += 1;
                }
            }
        }
        self.order_leaves_by_counts(&count);
    }
}

impl AllHits {
    /// Trace `rays` through `bvh` (in parallel; the result does not depend on
    /// the thread count). Triangle ids are input positions, so they stay
    /// meaningful when the triangles are re-partitioned by another build.
    #[must_use]
    pub fn trace(bvh: &Bvh, rays: &[Ray]) -> AllHits {
        AllHits::trace_filtered(bvh, rays, &|_| true)
    }

    /// [`AllHits::trace`] recording only the hits `filter` accepts (an
    /// occlusion filter, as [`srdh_core::occluded_filtered`] takes one; a
    /// hit's primitive id is its input position): for a filter that is a
    /// function of its [`Hit`], the hits that end the filtered traversal,
    /// which is what the SRDH build's cost model and the kernel choice
    /// then price.
    #[must_use]
    pub fn trace_filtered(bvh: &Bvh, rays: &[Ray], filter: &(dyn Fn(Hit) -> bool + Sync)) -> AllHits {
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = rays
            .par_chunks(256)
            .map(|chunk| {
                let mut counts = Vec::with_capacity(chunk.len());
                let mut ids = Vec::new();
                for ray in chunk {
                    let before = ids.len();
                    all_hits(bvh, ray, filter, &mut ids);
                    ids[before..].sort_unstable();
                    counts.push((ids.len() - before) as u32);
                }
                (counts, ids)
            })
            .collect();
        let mut offsets = Vec::with_capacity(rays.len() + 1);
        offsets.push(0);
        let mut triangles = Vec::with_capacity(chunks.iter().map(|c| c.1.len()).sum());
        for (counts, ids) in chunks {
            for c in counts {
                offsets.push(offsets.last().copied().unwrap_or(0) + c as usize);
            }
            triangles.extend_from_slice(&ids);
        }
        AllHits {
            offsets,
            triangles,
            triangle_count: bvh.triangles().len(),
        }
    }

    /// Triangles of the tree the rays were traced through; every recorded id
    /// is below it.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.triangle_count
    }

    /// The input triangles ray `ray` hits, ascending (empty past the end).
    #[must_use]
    pub fn hits(&self, ray: usize) -> &[u32] {
        match (self.offsets.get(ray), self.offsets.get(ray + 1)) {
            (Some(&a), Some(&b)) => &self.triangles[a..b],
            _ => &[],
        }
    }

    /// Rays recorded.
    #[must_use]
    pub fn ray_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Hits recorded over all rays.
    #[must_use]
    pub fn total_hits(&self) -> usize {
        self.triangles.len()
    }

    /// Whether ray `ray` hits input triangle `triangle` (false past the end).
    #[must_use]
    pub fn hits_triangle(&self, ray: usize, triangle: u32) -> bool {
        self.hits(ray).binary_search(&triangle).is_ok()
    }

    /// Rays with at least one hit.
    #[must_use]
    pub fn occluded_rays(&self) -> usize {
        self.offsets.windows(2).filter(|w| w[1] > w[0]).count()
    }
}

/// Append the input ids of every triangle `ray` hits that `filter` accepts.
fn all_hits(bvh: &Bvh, ray: &Ray, filter: &(dyn Fn(Hit) -> bool + Sync), out: &mut Vec<u32>) {
    let ids = bvh.source_index();
    let mut prepared = PreparedRay::new(ray);
    traverse(
        &bvh.view(),
        &mut prepared,
        &mut (),
        &mut LeftFirst,
        |index, triangle, ray| {
            if let Some(hit) = triangle.intersect_hit(ray) {
                let primitive = ids[index as usize];
                if filter(Hit::new(primitive, hit)) {
                    out.push(primitive);
                }
            }
            Step::Continue
        },
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sah::{build_sah, SahConfig};
    use srdh_core::Triangle;

    #[test]
    fn every_hit_is_found_and_nothing_else() {
        // A stack of parallel squares (two triangles each) along z.
        let mut tris = Vec::new();
        for k in 0..20 {
            let z = k as f32;
            tris.push(Triangle::new([0.0, 0.0, z], [4.0, 0.0, z], [4.0, 4.0, z]));
            tris.push(Triangle::new([0.0, 0.0, z], [4.0, 4.0, z], [0.0, 4.0, z]));
        }
        let bvh = build_sah(&tris, &SahConfig::default()).unwrap();
        let rays = [
            Ray::new([1.0, 3.0, -1.0], [0.0, 0.0, 1.0], 0.0, 5.5), // z = 0..=4
            Ray::new([9.0, 9.0, -1.0], [0.0, 0.0, 1.0], 0.0, 100.0), // misses
            Ray::new([3.0, 1.0, 30.0], [0.0, 0.0, -1.0], 11.0, 30.0), // z = 19..=0
        ];
        let hits = AllHits::trace(&bvh, &rays);
        assert_eq!(hits.ray_count(), 3);
        assert_eq!(hits.hits(0), &[1, 3, 5, 7, 9]);
        assert!(hits.hits(1).is_empty());
        assert_eq!(hits.hits(2), &(0..20).map(|k| 2 * k).collect::<Vec<_>>()[..]);
        assert_eq!(hits.occluded_rays(), 2);
        assert_eq!(hits.total_hits(), 25);
    }
}

//! Stage 2: trace the representative rays through the stage-1 tree and
//! record *every* triangle each one hits, not just the first.

use crate::tree::Bvh;
use rayon::prelude::*;
use srdh_core::{PreparedRay, Ray, MAX_DEPTH};

/// Every hit of every ray, compactly: ray `i` hits the input triangles
/// `triangles[offsets[i] .. offsets[i + 1]]`, in ascending order.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct AllHits {
    offsets: Vec<usize>,
    triangles: Vec<u32>,
    /// Triangles of the traced tree: every id is below it.
    triangle_count: usize,
}

impl AllHits {
    /// Trace `rays` through `bvh` (in parallel; the result does not depend on
    /// the thread count). Triangle ids are input positions, so they stay
    /// meaningful when the triangles are re-partitioned by another build.
    #[must_use]
    pub fn trace(bvh: &Bvh, rays: &[Ray]) -> AllHits {
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = rays
            .par_chunks(256)
            .map(|chunk| {
                let mut counts = Vec::with_capacity(chunk.len());
                let mut ids = Vec::new();
                for ray in chunk {
                    let before = ids.len();
                    all_hits(bvh, ray, &mut ids);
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

    /// Rays with at least one hit.
    #[must_use]
    pub fn occluded_rays(&self) -> usize {
        self.offsets.windows(2).filter(|w| w[1] > w[0]).count()
    }
}

/// Append the input ids of every triangle `ray` hits.
fn all_hits(bvh: &Bvh, ray: &Ray, out: &mut Vec<u32>) {
    let prepared = PreparedRay::new(ray);
    let nodes = bvh.nodes();
    if nodes.is_empty() || !prepared.is_traceable() {
        return;
    }
    let mut stack = [0u32; MAX_DEPTH];
    let mut len = 1;
    while len > 0 {
        len -= 1;
        let node = &nodes[stack[len] as usize];
        if !prepared.hits_box(&node.min, &node.max) {
            continue;
        }
        if node.is_leaf() {
            let first = node.index as usize;
            for i in first..first + node.triangle_count() as usize {
                if bvh.triangles()[i].intersect(&prepared).is_some() {
                    out.push(bvh.source_index()[i]);
                }
            }
        } else {
            // Depth-first, one pending sibling per level: `len < MAX_DEPTH`.
            stack[len] = node.index;
            stack[len + 1] = node.index + 1;
            len += 2;
        }
    }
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

//! The wide traversal: the any-hit loop over the wide nodes, its filtered
//! twin, and the four-lane slab test.

use super::{WideCounter, WideNode, INDEX_BITS, MAX_WIDE_INDEX, STACK, WIDTH};
use crate::geometry::{PreparedRay, TriangleHit};
use crate::Triangle;
use core::mem::MaybeUninit;

/// A pending child: its child word.
type Entry = u32;

/// Any hit through the wide nodes. `wide` and `triangles` must satisfy the
/// invariants [`crate::BvhView`] proves of its wide array.
#[inline(always)]
pub(crate) fn traverse<C: WideCounter>(
    wide: &[WideNode],
    triangles: &[Triangle],
    ray: &PreparedRay,
    counter: &mut C,
) -> bool {
    if wide.is_empty() || !ray.is_traceable() {
        return false;
    }
    traverse_from(wide, triangles, WideNode::inner_word(0), ray, counter)
}

/// Any hit in the subtree of child word `start` (an inner node's or a
/// leaf's, valid in `wide`), for a traceable ray.
#[inline(always)]
pub(crate) fn traverse_from<C: WideCounter>(
    wide: &[WideNode],
    triangles: &[Triangle],
    start: u32,
    ray: &PreparedRay,
    counter: &mut C,
) -> bool {
    let lanes = WideRay::new(ray);
    let octant = (ray.negative_bits() & 0b111) as usize;
    // Uninitialised: zeroing 1.5 KiB per ray would cost more than a short
    // ray's whole traversal; only entries written are ever read.
    let mut stack = [MaybeUninit::<Entry>::uninit(); STACK];
    let mut len = 0usize;
    if start >> INDEX_BITS != 0 {
        return leaf_hits(triangles, start, ray, counter);
    }
    let mut index = start;
    loop {
        // SAFETY: `index` is 0 (the array is non-empty), `start` or an inner
        // child's index, which `BvhView` proved are in bounds.
        let node = unsafe { wide.get_unchecked(index as usize) };
        counter.node(node.arity);
        let hits = lanes.hit_mask(node);
        if hits != 0 {
            // SAFETY: `octant < 8`.
            let order = u32::from(unsafe { *node.order.get_unchecked(octant) });
            // Push the hit children last-visited first, so the first pops
            // first: every slot is written and only a hit one kept, without
            // a branch on the mask.
            for k in (0..WIDTH as u32).rev() {
                let slot = ((order >> (2 * k)) & 3) as usize;
                // SAFETY: `len + 3 < STACK` by the depth bound above, which
                // `BvhView` proved; `slot < WIDTH`.
                unsafe {
                    stack
                        .get_unchecked_mut(len)
                        .write(*node.child.get_unchecked(slot));
                }
                len += (hits >> slot & 1) as usize;
            }
        }
        loop {
            if len == 0 {
                return false;
            }
            len -= 1;
            // SAFETY: entries below `len` were written (each push writes
            // slot `len` before `len` passes it).
            let entry = unsafe { stack.get_unchecked(len).assume_init() };
            if entry >> INDEX_BITS == 0 {
                index = entry;
                break;
            }
            if leaf_hits(triangles, entry, ray, counter) {
                return true;
            }
        }
    }
}

/// Whether `ray` hits a triangle of the leaf whose child word is `leaf`
/// (its range valid in `triangles`), tested in order.
#[inline(always)]
fn leaf_hits<C: WideCounter>(triangles: &[Triangle], leaf: u32, ray: &PreparedRay, counter: &mut C) -> bool {
    let (first, count) = ((leaf & MAX_WIDE_INDEX) as usize, (leaf >> INDEX_BITS) as usize);
    // SAFETY: `BvhView` proved every leaf range is in bounds.
    let leaf = unsafe { triangles.get_unchecked(first..first + count) };
    for triangle in leaf {
        counter.triangle();
        if triangle.intersect(ray).is_some() {
            return true;
        }
    }
    false
}

/// [`traverse`] in which a hit ends the ray only when `accept(triangle
/// index, hit)` says so: the filtered traversal's twin of the hot loop, so
/// that the unfiltered loop compiles as it did (docs/decisions.md,
/// *Filtered twins*); the tests hold the two to the same answers and
/// counts.
#[inline(always)]
pub(crate) fn traverse_filtered<C: WideCounter>(
    wide: &[WideNode],
    triangles: &[Triangle],
    ray: &PreparedRay,
    counter: &mut C,
    accept: &mut impl FnMut(u32, TriangleHit) -> bool,
) -> bool {
    if wide.is_empty() || !ray.is_traceable() {
        return false;
    }
    let lanes = WideRay::new(ray);
    let octant = (ray.negative_bits() & 0b111) as usize;
    // Uninitialised, as in `traverse_from`.
    let mut stack = [MaybeUninit::<Entry>::uninit(); STACK];
    let mut len = 0usize;
    let mut index = WideNode::inner_word(0);
    loop {
        // SAFETY: as in `traverse_from`.
        let node = unsafe { wide.get_unchecked(index as usize) };
        counter.node(node.arity);
        let hits = lanes.hit_mask(node);
        if hits != 0 {
            // SAFETY: `octant < 8`.
            let order = u32::from(unsafe { *node.order.get_unchecked(octant) });
            for k in (0..WIDTH as u32).rev() {
                let slot = ((order >> (2 * k)) & 3) as usize;
                // SAFETY: as in `traverse_from`.
                unsafe {
                    stack
                        .get_unchecked_mut(len)
                        .write(*node.child.get_unchecked(slot));
                }
                len += (hits >> slot & 1) as usize;
            }
        }
        loop {
            if len == 0 {
                return false;
            }
            len -= 1;
            // SAFETY: as in `traverse_from`.
            let entry = unsafe { stack.get_unchecked(len).assume_init() };
            if entry >> INDEX_BITS == 0 {
                index = entry;
                break;
            }
            let (first, count) = (entry & MAX_WIDE_INDEX, (entry >> INDEX_BITS) as usize);
            // SAFETY: `BvhView` proved every leaf range is in bounds.
            let leaf = unsafe { triangles.get_unchecked(first as usize..first as usize + count) };
            for (triangle, at) in leaf.iter().zip(first..) {
                counter.triangle();
                if triangle.intersect_hit(ray).is_some_and(|hit| accept(at, hit)) {
                    return true;
                }
            }
        }
    }
}

/// A ray's constants for the four-lane slab test: each lane tests one child
/// with exactly the arithmetic of [`PreparedRay::hits_box`], the near and
/// far planes picked once per ray from the sign of `1/d` (for finite `1/d`
/// the sign picks the smaller product, as the binary test's min does; a
/// zero direction's `1/d` is `+inf` and picks the lower plane, which gives
/// the closed slab in both forms).
struct WideRay {
    origin: [f32; 3],
    inv: [f32; 3],
    /// Index into `bounds` of each axis's near and far planes.
    near: [usize; 3],
    far: [usize; 3],
    tmin: f32,
    tmax: f32,
}

impl WideRay {
    #[inline(always)]
    fn new(ray: &PreparedRay) -> WideRay {
        let (origin, inv) = ray.slab_constants();
        let upper_is_near = |a: usize| usize::from(inv[a].is_sign_negative());
        WideRay {
            origin,
            inv,
            near: core::array::from_fn(|a| 2 * a + upper_is_near(a)),
            far: core::array::from_fn(|a| 2 * a + 1 - upper_is_near(a)),
            tmin: ray.tmin(),
            tmax: ray.tmax(),
        }
    }

    /// Bit `slot` set when the segment touches that slot's box.
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2", not(srdh_portable_slab)))]
    #[inline(always)]
    fn hit_mask(&self, node: &WideNode) -> u32 {
        use core::arch::x86_64::{
            __m128, _mm_add_ps, _mm_andnot_ps, _mm_cmple_ps, _mm_loadu_ps, _mm_max_ps, _mm_min_ps,
            _mm_movemask_ps, _mm_mul_ps, _mm_set1_ps, _mm_sub_ps,
        };
        // SAFETY: every plane is four `f32`s inside `node.bounds` (the
        // indices are below 6), and SSE2 is enabled (the `cfg`).
        unsafe {
            let plane = |i: usize| _mm_loadu_ps(node.bounds.get_unchecked(i).as_ptr());
            let slab = |a: usize, i: usize| -> __m128 {
                _mm_mul_ps(
                    _mm_sub_ps(plane(i), _mm_set1_ps(self.origin[a])),
                    _mm_set1_ps(self.inv[a]),
                )
            };
            // `_mm_max_ps(a, b)` is `a > b ? a : b`: a NaN lane (a plane
            // through the origin of a parallel ray) keeps the accumulator.
            let near = _mm_max_ps(
                slab(2, self.near[2]),
                _mm_max_ps(
                    slab(1, self.near[1]),
                    _mm_max_ps(slab(0, self.near[0]), _mm_set1_ps(self.tmin)),
                ),
            );
            let far = _mm_min_ps(
                slab(2, self.far[2]),
                _mm_min_ps(
                    slab(1, self.far[1]),
                    _mm_min_ps(slab(0, self.far[0]), _mm_set1_ps(self.tmax)),
                ),
            );
            let accept = if self.tmin >= 0.0 {
                _mm_cmple_ps(
                    _mm_mul_ps(near, _mm_set1_ps(crate::geometry::NEAR_SCALE)),
                    _mm_mul_ps(far, _mm_set1_ps(crate::geometry::FAR_SCALE)),
                )
            } else {
                let sign = _mm_set1_ps(-0.0);
                let widen = _mm_set1_ps(crate::geometry::WIDEN);
                let (near_abs, far_abs) = (_mm_andnot_ps(sign, near), _mm_andnot_ps(sign, far));
                _mm_cmple_ps(
                    _mm_sub_ps(near, _mm_mul_ps(near_abs, widen)),
                    _mm_add_ps(far, _mm_mul_ps(far_abs, widen)),
                )
            };
            _mm_movemask_ps(accept) as u32
        }
    }

    /// Bit `slot` set when the segment touches that slot's box: the portable
    /// form, lane by lane, and the reference the SSE2 path is tested against.
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse2", not(srdh_portable_slab))))]
    #[inline(always)]
    fn hit_mask(&self, node: &WideNode) -> u32 {
        self.hit_mask_portable(node)
    }

    #[cfg_attr(
        all(target_arch = "x86_64", target_feature = "sse2", not(srdh_portable_slab)),
        allow(dead_code)
    )]
    #[inline(always)]
    fn hit_mask_portable(&self, node: &WideNode) -> u32 {
        let mut mask = 0;
        for slot in 0..WIDTH {
            let (mut near, mut far) = (self.tmin, self.tmax);
            for a in 0..3 {
                let n = (node.bounds[self.near[a]][slot] - self.origin[a]) * self.inv[a];
                let f = (node.bounds[self.far[a]][slot] - self.origin[a]) * self.inv[a];
                // x86's `maxps(n, near)` and `minps(f, far)`, NaN rule included.
                near = if n > near { n } else { near };
                far = if f < far { f } else { far };
            }
            let accept = if self.tmin >= 0.0 {
                near * crate::geometry::NEAR_SCALE <= far * crate::geometry::FAR_SCALE
            } else {
                let widen = crate::geometry::WIDEN;
                near - near.abs() * widen <= far + far.abs() * widen
            };
            mask |= u32::from(accept) << slot;
        }
        mask
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Ray;

    /// Every lane of the wide slab test answers as the binary box test does
    /// for that lane's box, over axis-parallel, subnormal and ordinary rays
    /// and empty slots.
    #[test]
    fn each_lane_answers_as_the_binary_box_test() {
        let dirs = [0.0, -0.0, 1e-40, -1e-40, 1.0, -1.0, 0.37, -3.5];
        let origins = [-1.0, 0.0, 0.5, 1.0, 2.0];
        let boxes = [
            ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
            ([0.0, 0.0, 1.0], [1.0, 1.0, 1.0]),
            ([0.5, -1.0, 0.0], [2.0, 0.5, 0.25]),
        ];
        let mut node = WideNode::EMPTY;
        node.arity = 3;
        for (slot, (min, max)) in boxes.iter().enumerate() {
            node.set_slot_box(slot, *min, *max);
        }
        let mut cases = 0;
        for (tmin, tmax) in [(0.0, 1.0), (0.0, f32::INFINITY), (-2.0, 0.75)] {
            for i in 0..40 * 40 * 40 {
                let pick = |k: usize| (origins[k % 5], dirs[k / 5 % 8]);
                let (ox, dx) = pick(i % 40);
                let (oy, dy) = pick(i / 40 % 40);
                let (oz, dz) = pick(i / 1600);
                let ray = Ray::new([ox, oy, oz], [dx, dy, dz], tmin, tmax);
                if !ray.is_traceable() {
                    continue;
                }
                let p = PreparedRay::new(&ray);
                let lanes = WideRay::new(&p);
                let mask = lanes.hit_mask(&node);
                assert_eq!(mask, lanes.hit_mask_portable(&node), "{ray:?}");
                for (slot, (min, max)) in boxes.iter().enumerate() {
                    assert_eq!(mask >> slot & 1 != 0, p.hits_box(min, max), "{ray:?} slot {slot}");
                }
                assert_eq!(mask >> 3, 0, "the empty slot is never hit: {ray:?}");
                cases += 1;
            }
        }
        assert!(cases > 100_000, "{cases}");
    }
}

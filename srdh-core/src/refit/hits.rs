//! What the rays hit: every ray's hits recorded once, the fixed kernels'
//! tests, and the leaf orders chosen from the hits.

use crate::geometry::PreparedRay;
use crate::node::{Axis, Kernel};
use crate::traverse::occluded_counted_with_order;
use crate::view::BvhView;
use crate::visit::{traverse, LeftFirst, Step};
use crate::{Ray, Triangle};
use core::mem::MaybeUninit;

/// Prepare every ray once into `words`, which [`Layout`](super::Layout) sized for them.
pub(super) fn prepare<'s>(words: &'s mut [u32], rays: &[Ray]) -> &'s [PreparedRay] {
    // SAFETY: `MaybeUninit` has no invalid bit patterns, so viewing
    // initialised `u32`s as it is sound; `align_to_mut` keeps the middle
    // part aligned for `PreparedRay`.
    let (_, slots, _) = unsafe { words.align_to_mut::<MaybeUninit<PreparedRay>>() };
    let n = slots.len().min(rays.len());
    for (slot, ray) in slots.iter_mut().zip(rays) {
        slot.write(PreparedRay::new(ray));
    }
    // SAFETY: the first `n` slots were written just above, and
    // `PreparedRay` is `Copy` (nothing to drop); `n <= slots.len()`.
    unsafe { core::slice::from_raw_parts(slots.as_ptr().cast::<PreparedRay>(), n) }
}

/// Tests of `ray` through `view`'s binary tree with every node on `kernel`
/// (on its stored kernel axis): srdh-build's `fixed_cost_per_ray`, per ray.
pub(super) fn fixed_tests(view: &BvhView<'_>, ray: &Ray, kernel: Kernel) -> u64 {
    let negative = ray.dir.map(f32::is_sign_negative);
    let (_, stats) = occluded_counted_with_order(view, ray, |_, node| {
        kernel.right_first(negative[node.axis().map_or(0, Axis::index)])
    });
    stats.nodes + stats.triangles
}

/// Call `hit` with the position of every triangle of `view` that `ray`
/// hits, ascending: left child first, each leaf in order.
pub(super) fn all_hits(view: &BvhView<'_>, ray: &PreparedRay, mut hit: impl FnMut(u32)) {
    traverse(
        view,
        &mut ray.clone(),
        &mut (),
        &mut LeftFirst,
        |index, triangle, ray| {
            if triangle.intersect(ray).is_some() {
                hit(index);
            }
            Step::Continue
        },
    );
}

/// Record every ray's hits: ray `r`'s positions are
/// `hits[offsets[r]..offsets[r + 1]]`, ascending. Returns how many there
/// are, counted on past `hits`'s end (whose excess is not written; the
/// offsets are then meaningless).
pub(super) fn record_hits(
    view: &BvhView<'_>,
    rays: &[PreparedRay],
    offsets: &mut [u32],
    hits: &mut [u32],
) -> usize {
    let mut total = 0usize;
    for (r, ray) in rays.iter().enumerate() {
        offsets[r] = total.min(u32::MAX as usize) as u32;
        all_hits(view, ray, |t| {
            if let Some(slot) = hits.get_mut(total) {
                *slot = t;
            }
            total += 1;
        });
    }
    offsets[rays.len()] = total.min(u32::MAX as usize) as u32;
    total
}

/// The hits of ray `r`.
#[inline]
pub(super) fn hits_of<'h>(offsets: &[u32], hits: &'h [u32], r: u32) -> &'h [u32] {
    let (a, b) = (offsets[r as usize] as usize, offsets[r as usize + 1] as usize);
    &hits[a..b]
}

/// Whether the ascending `hits` hold a position in `lo..hi`.
#[inline]
pub(super) fn any_in(hits: &[u32], lo: u32, hi: u32) -> bool {
    let i = hits.partition_point(|&p| p < lo);
    i < hits.len() && hits[i] < hi
}

/// Triangle tests a leaf over `first..first + count` makes for a ray whose
/// hits are `hits`: up to and including the first hit.
#[inline]
pub(super) fn leaf_tests(hits: &[u32], first: u32, count: u32) -> u32 {
    let i = hits.partition_point(|&p| p < first);
    match hits.get(i) {
        Some(&p) if p - first < count => p - first + 1,
        _ => count,
    }
}

/// Choose every leaf's triangle order, as srdh-build's
/// `Bvh::order_leaves_by_hits` does (the most-hit first, then the larger,
/// then as they were), without moving anything yet: `positions[t]` becomes
/// the position triangle `t` moves to, and every ray's hits are renumbered
/// (and sorted again) to match. `keys` holds three words per triangle of
/// the largest leaf.
pub(super) fn order_leaves(
    view: &BvhView<'_>,
    offsets: &[u32],
    hits: &mut [u32],
    positions: &mut [u32],
    keys: &mut [u32],
) {
    positions.fill(0);
    for &t in hits.iter() {
        positions[t as usize] = positions[t as usize].saturating_add(1);
    }
    let triangles = view.triangles();
    for leaf in view.nodes().iter().filter(|n| n.is_leaf()) {
        let (first, count) = (leaf.index as usize, leaf.triangle_count() as usize);
        if count == 1 {
            positions[first] = first as u32;
            continue;
        }
        let keys: &mut [[u32; 3]] = bytemuck::cast_slice_mut(&mut keys[..3 * count]);
        for (i, key) in keys.iter_mut().enumerate() {
            let t = first + i;
            *key = [positions[t], triangles[t].doubled_area().to_bits(), i as u32];
        }
        // A stable sort by (hits, area), both descending: the index breaks ties.
        keys.sort_unstable_by(|a, b| {
            b[0].cmp(&a[0])
                .then_with(|| f32::from_bits(b[1]).total_cmp(&f32::from_bits(a[1])))
                .then_with(|| a[2].cmp(&b[2]))
        });
        for (k, key) in keys.iter().enumerate() {
            positions[first + key[2] as usize] = (first + k) as u32;
        }
    }
    for t in hits.iter_mut() {
        *t = positions[*t as usize];
    }
    for r in 0..offsets.len() - 1 {
        let (a, b) = (offsets[r] as usize, offsets[r + 1] as usize);
        hits[a..b].sort_unstable();
    }
}

/// Move every triangle (and its id, if the blob has ids) to
/// `positions[t]`, following each cycle of the permutation once; the top
/// bit of `positions` marks the places done (positions are below 2^31).
pub(super) fn move_triangles(positions: &mut [u32], triangles: &mut [Triangle], ids: &mut [u32]) {
    const DONE: u32 = 1 << 31;
    for start in 0..positions.len() {
        if positions[start] & DONE != 0 {
            continue;
        }
        if positions[start] as usize == start {
            positions[start] |= DONE;
            continue;
        }
        // The element from `from` goes to `positions[from]`; the one there
        // is carried on, until the cycle comes back to `start`.
        let mut carry = (triangles[start], ids.get(start).copied());
        let mut from = start;
        loop {
            let to = (positions[from] & !DONE) as usize;
            positions[from] |= DONE;
            let taken = (triangles[to], ids.get(to).copied());
            triangles[to] = carry.0;
            if let (Some(slot), Some(id)) = (ids.get_mut(to), carry.1) {
                *slot = id;
            }
            if to == start {
                break;
            }
            carry = taken;
            from = to;
        }
    }
}

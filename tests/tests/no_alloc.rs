//! The traced path never allocates: a counting global allocator (this test
//! binary's own) watches `BvhView::from_bytes`, `BvhView::new`, `occluded`,
//! `occluded_counted`, `occluded_counted_wide`, `occluded_batch`, `occluded_reference`,
//! `occluded_filtered` and `occluded_filtered_batch` over thousands of rays.

use srdh_build::blob::encode_blob;
use srdh_build::sah::SahConfig;
use srdh_core::{
    occluded, occluded_batch, occluded_counted, occluded_counted_wide, occluded_filtered,
    occluded_filtered_batch, occluded_reference, BvhView, Hit, Kernel, Ray,
};
use srdh_tests::{build, random_ray, random_soup, Rng};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;

/// Counts the allocations made on a thread while that thread is counting
/// (per thread, so the test harness's own threads do not interfere).
struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn note_allocation() {
    // `try_with`: the thread-locals may be gone while a thread shuts down.
    let _ = COUNTING.try_with(|counting| {
        if counting.get() {
            let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        }
    });
}

// SAFETY: every call is forwarded unchanged to `System`.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Run `f` and return its result with the number of allocations it made.
fn count_allocations<R>(f: impl FnOnce() -> R) -> (R, usize) {
    ALLOCATIONS.with(|n| n.set(0));
    COUNTING.with(|c| c.set(true));
    let result = f();
    COUNTING.with(|c| c.set(false));
    (result, ALLOCATIONS.with(Cell::get))
}

#[test]
fn the_counter_sees_allocations() {
    let (_, n) = count_allocations(|| black_box(Box::new(7u64)));
    assert_eq!(n, 1);
    let (_, n) = count_allocations(|| black_box(vec![0u8; 100]));
    assert_eq!(n, 1);
    let (_, n) = count_allocations(|| black_box(1 + 1));
    assert_eq!(n, 0);
}

#[test]
fn tracing_a_mapped_blob_does_not_allocate() {
    // Everything that may allocate happens before counting starts.
    let mut rng = Rng::new(11);
    let triangles = random_soup(&mut rng, 3000, 20.0);
    let mut bvh = build(&triangles, &SahConfig::default());
    bvh.set_kernels(|i, _| Kernel::ALL[i % 4]);
    let blob = encode_blob(bvh.view()).unwrap();
    let mut corrupt = encode_blob(bvh.view()).unwrap();
    let last = corrupt.len() - 1;
    corrupt[last] ^= 1;
    let rays: Vec<Ray> = (0..5000)
        .map(|_| random_ray(&mut rng, &triangles, 30.0))
        .collect();
    let mut answers = vec![false; rays.len()];
    let mut filtered_answers = vec![false; rays.len()];
    let mut short_answers = vec![false; 10];
    // An alpha mask over the primitive ids, and a filter that rejects all.
    let mask = |hit: Hit| hit.primitive.wrapping_mul(0x9E37_79B1) >> 31 == 0 && hit.u + hit.v <= 1.0;

    let ((hits, nodes, batch_hits, filtered_hits), allocations) = count_allocations(|| {
        let mut hits = 0usize;
        let mut nodes = 0u64;
        for chunk in rays.chunks(500) {
            // Validating the blob (header, checksum, archive, tree) each time.
            let view = BvhView::from_bytes(black_box(&blob)).unwrap();
            assert!(BvhView::from_bytes(black_box(&corrupt)).is_err());
            // The binary tree alone, validated from the mapped arrays.
            let binary = BvhView::new(view.nodes(), view.triangles()).unwrap();
            for ray in chunk {
                // The wide tree (what a blob traces) and the binary one.
                let hit = occluded(&view, black_box(ray));
                let (wide, _) = occluded_counted_wide(&view, ray);
                let (counted, stats) = occluded_counted(&binary, ray);
                let (reference, _) = occluded_reference(&binary, ray);
                assert!(hit == wide && hit == counted && hit == reference && hit == occluded(&binary, ray));
                assert!(
                    !occluded_filtered(&view, ray, |_| false) && !occluded_filtered(&binary, ray, |_| false)
                );
                assert!(occluded_filtered(&view, ray, mask) <= hit);
                hits += usize::from(hit);
                nodes += stats.nodes;
            }
        }
        let view = BvhView::from_bytes(&blob).unwrap();
        occluded_batch(&view, &rays, &mut answers).unwrap();
        assert!(occluded_batch(&view, &rays, &mut short_answers).is_err());
        occluded_filtered_batch(&view, &rays, &mut filtered_answers, mask).unwrap();
        let count = |answers: &[bool]| answers.iter().filter(|&&a| a).count();
        (hits, nodes, count(&answers), count(&filtered_answers))
    });
    assert_eq!(allocations, 0, "the traced path allocated {allocations} times");
    // The work was real.
    assert_eq!(hits, batch_hits);
    assert!(hits > 500 && hits < 4500, "{hits} hits");
    assert!(
        filtered_hits > 100 && filtered_hits < hits,
        "{filtered_hits} filtered hits"
    );
    assert!(nodes > 5000 * 3, "{nodes} nodes visited");
}

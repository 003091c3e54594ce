//! What every traced ray must satisfy.

use srdh_core::{
    occluded, occluded_batch, occluded_brute_force, occluded_counted, occluded_reference,
    BatchLengthMismatch, BvhView, Ray, Triangle,
};

/// `ray` on the validated `view`, whose tree must answer for exactly the
/// triangles `soup` (its own, or a build's input in any order): the fast
/// loop equals testing every triangle (exactly: the core guarantees it), the
/// counted loop equals the recursive reference in answer and counts, and no
/// node or triangle is visited twice.
pub(crate) fn check_ray(view: &BvhView<'_>, soup: &[Triangle], ray: &Ray) {
    let hit = occluded(view, ray);
    assert_eq!(
        hit,
        occluded_brute_force(soup, ray),
        "tree and brute force disagree on {ray:?} (bits {:08x?})",
        bits(ray)
    );
    if !ray.is_traceable() {
        assert!(!hit, "a degenerate ray is occluded: {ray:?}");
    }
    let (counted, stats) = occluded_counted(view, ray);
    assert_eq!(counted, hit, "counted traversal disagrees on {ray:?}");
    assert!(
        stats.nodes <= view.nodes().len() as u64 && stats.triangles <= view.triangles().len() as u64,
        "{stats:?} for a tree of {} nodes, {} triangles",
        view.nodes().len(),
        view.triangles().len()
    );
    assert_eq!(
        occluded_reference(view, ray),
        (hit, stats),
        "reference traversal differs on {ray:?}"
    );
}

/// [`check_ray`] for each ray, and the batch entry point agrees.
pub(crate) fn check_rays(view: &BvhView<'_>, soup: &[Triangle], rays: &[Ray]) {
    for ray in rays {
        check_ray(view, soup, ray);
    }
    let mut answers = vec![false; rays.len()];
    assert_eq!(occluded_batch(view, rays, &mut answers), Ok(()));
    for (ray, &answer) in rays.iter().zip(&answers) {
        assert_eq!(answer, occluded(view, ray));
    }
    let mut short = vec![false; rays.len() + 1];
    assert_eq!(
        occluded_batch(view, rays, &mut short),
        Err(BatchLengthMismatch {
            rays: rays.len(),
            answers: rays.len() + 1
        })
    );
}

fn bits(ray: &Ray) -> [u32; 8] {
    let [ox, oy, oz] = ray.origin;
    let [dx, dy, dz] = ray.dir;
    [ox, oy, oz, ray.tmin, dx, dy, dz, ray.tmax].map(f32::to_bits)
}

/// The six faces of the unit cube whose corner `i` is `(i & 1, i >> 1 & 1,
/// i >> 2 & 1)`, each as four corner indices wound outward: the closed mesh
/// the watertightness seeds and checks are made of.
pub(crate) const CUBE_FACES: [[u32; 4]; 6] = [
    [0, 2, 3, 1],
    [4, 5, 7, 6],
    [0, 1, 5, 4],
    [2, 6, 7, 3],
    [0, 4, 6, 2],
    [1, 3, 7, 5],
];

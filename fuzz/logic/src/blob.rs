//! The `blob` target: hostile bytes through [`BvhView::from_bytes`].

use crate::check::check_rays;
use srdh_build::blob::{encode_blob, BlobBytes};
use srdh_core::blob::{header, BLOB_ALIGN, HEADER_LEN};
use srdh_core::{BlobError, BvhView, Ray, Triangle, MAX_DEPTH};

/// Control bit: before validating, rewrite the header's payload length and
/// checksum to match the bytes, so that mutations reach the archive and tree
/// checks instead of stopping at the checksum.
pub const FIX_HEADER: u8 = 0x10;

/// Input: one control byte, then the blob's bytes.
///
/// The control byte's low four bits pick a misalignment `k` (0 to 15) and
/// bit [`FIX_HEADER`] asks for the header fix-up. The blob is copied into a
/// 16-byte-aligned buffer and validated; when accepted, its tree must trace a
/// fixed set of rays and rays aimed at its own triangles and boxes exactly as
/// testing every triangle does, and must survive a round trip through the
/// writer. When `k > 0` the same bytes, `k` bytes past an aligned address,
/// must be refused as [`BlobError::Misaligned`] by `k` (or, shorter than a
/// header, as [`BlobError::Truncated`]).
pub fn blob(data: &[u8]) {
    let Some((&control, bytes)) = data.split_first() else {
        return;
    };
    let mut buf = aligned_copy(bytes, 0);
    if control & FIX_HEADER != 0 && buf.len() >= HEADER_LEN {
        let fixed = header(&buf[HEADER_LEN..]);
        // Length and CRC only: magic, version, byte order and reserved word
        // stay as the input has them.
        buf[16..28].copy_from_slice(&fixed[16..28]);
    }
    if let Ok(view) = BvhView::from_bytes(&buf) {
        check_accepted(&view);
    }
    let shift = usize::from(control & 0x0f);
    if shift != 0 {
        let shifted = aligned_copy(&buf, shift);
        let expected = if buf.len() < HEADER_LEN {
            BlobError::Truncated {
                needed: HEADER_LEN as u64,
                found: buf.len(),
            }
        } else {
            BlobError::Misaligned {
                required: BLOB_ALIGN,
                offset: shift,
            }
        };
        assert_eq!(BvhView::from_bytes(&shifted[shift..]).err(), Some(expected));
    }
}

/// `shift` zero bytes and then `bytes`, in a buffer that starts on a
/// [`BLOB_ALIGN`] boundary.
fn aligned_copy(bytes: &[u8], shift: usize) -> BlobBytes {
    let mut buf = BlobBytes::with_capacity(shift + bytes.len());
    buf.extend_from_slice(&[0; BLOB_ALIGN][..shift]);
    buf.extend_from_slice(bytes);
    // (An empty buffer has no allocation, so no meaningful address.)
    assert!(buf.is_empty() || buf.as_ptr() as usize % BLOB_ALIGN == 0);
    buf
}

fn check_accepted(view: &BvhView<'_>) {
    assert!(view.depth() as usize <= MAX_DEPTH);
    let blob = encode_blob(*view).expect("an accepted tree can be written");
    let again = BvhView::from_bytes(&blob).expect("a rewritten blob validates");
    assert!(again.nodes() == view.nodes() && again.triangles() == view.triangles());
    assert_eq!(again.depth(), view.depth());
    let mut rays = fixed_rays();
    rays.extend(derived_rays(view));
    check_rays(view, view.triangles(), &rays);
}

/// Rays that do not depend on the tree: along the axes through the origin,
/// from very far, unbounded, and degenerate ones.
pub(crate) fn fixed_rays() -> Vec<Ray> {
    let inf = f32::INFINITY;
    let mut rays = Vec::new();
    for axis in 0..3 {
        for sign in [1.0f32, -1.0] {
            let mut dir = [0.0; 3];
            dir[axis] = sign;
            let mut far = [0.0; 3];
            far[axis] = -sign * 1e30;
            rays.push(Ray::new([0.0; 3], dir, 0.0, inf));
            rays.push(Ray::new([0.0; 3], dir, -inf, inf));
            rays.push(Ray::new(far, dir, 0.0, inf));
            rays.push(Ray::new(far, dir.map(|d| d * 1e30), 0.0, 2.0));
        }
    }
    rays.push(Ray::new([-1e30, -1e30, -1e30], [1.0, 1.0, 1.0], 0.0, inf));
    rays.push(Ray::new([0.5, 0.5, -1e38], [-0.0, -0.0, 1e38], 0.0, 2.0));
    rays.push(Ray::new([0.0; 3], [1e-45, 1e-45, 1.0], 0.0, inf));
    rays.push(Ray::new([0.0; 3], [0.0; 3], 0.0, inf));
    rays.push(Ray::new([f32::NAN; 3], [1.0, 0.0, 0.0], 0.0, inf));
    rays.push(Ray::new([0.0; 3], [1.0, 0.0, 0.0], f32::NAN, inf));
    rays.push(Ray::new([0.0; 3], [1.0, 0.0, 0.0], 1.0, 0.0));
    rays
}

/// Rays aimed at the tree's own geometry: through a sample of triangle
/// centroids and vertices along each axis and a diagonal, and along a sample
/// of node box diagonals.
fn derived_rays(view: &BvhView<'_>) -> Vec<Ray> {
    let mut rays = Vec::new();
    let triangles = view.triangles();
    let step = triangles.len().div_ceil(16).max(1);
    for t in triangles.iter().step_by(step) {
        let centroid = centroid(t);
        for target in [centroid, t.v[0], t.v[1]] {
            rays.extend(rays_through(target, extent(&t.min(), &t.max())));
        }
    }
    let nodes = view.nodes();
    let step = nodes.len().div_ceil(8).max(1);
    for n in nodes.iter().step_by(step) {
        let dir = [0, 1, 2].map(|a| n.max[a] - n.min[a]);
        rays.push(Ray::new(n.min, dir, 0.0, 1.0));
        rays.push(Ray::new(n.max, dir.map(|d| -d), 0.0, 1.0));
        rays.push(Ray::new(n.min, [1.0, 0.0, 0.0], 0.0, f32::INFINITY));
    }
    rays
}

fn centroid(t: &Triangle) -> [f32; 3] {
    [0, 1, 2].map(|a| ((f64::from(t.v[0][a]) + f64::from(t.v[1][a]) + f64::from(t.v[2][a])) / 3.0) as f32)
}

fn extent(min: &[f32; 3], max: &[f32; 3]) -> f32 {
    (0..3).map(|a| max[a] - min[a]).fold(1.0, f32::max)
}

/// Segments through `p` from a distance `reach`, along each axis and the
/// diagonal, ending beyond `p`.
fn rays_through(p: [f32; 3], reach: f32) -> Vec<Ray> {
    let dirs = [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, -1.0],
        [1.0, 1.0, 1.0],
    ];
    dirs.iter()
        .map(|&d| {
            let origin = [0, 1, 2].map(|a| p[a] - d[a] * reach);
            Ray::new(origin, d.map(|x| x * reach), 0.0, 2.0)
        })
        .collect()
}

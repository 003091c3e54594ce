//! A firmware-style use of srdh-core: a solar controller that knows which
//! of its panels the terrain shades at each hour.
//!
//! - `build.rs` bakes the terrain with srdh-build on the build machine and
//!   writes the blob into `OUT_DIR`; no blob is committed.
//! - [`srdh_core::include_blob!`] compiles the blob in at the alignment the
//!   format needs; [`terrain`] validates it once, in place.
//! - [`shaded`] traces a fixed array of rays, one per panel, with the core
//!   API. This crate is `#![no_std]` and links no allocator, so nothing
//!   here can allocate.
#![no_std]

mod sun;

pub use sun::{sun_direction, HOURS};

use srdh_core::glam::Vec3;
use srdh_core::{include_blob, occluded_batch, BlobError, BvhView, Ray};

/// The terrain's blob, 64-byte aligned in the program's image.
static TERRAIN: &[u8] = include_blob!(concat!(env!("OUT_DIR"), "/terrain.srdh"));

/// How many panels there are.
pub const PANELS: usize = 8;

/// The panels: a row along the terrain's flat west side, 5 cm above it.
pub const PANEL_POSITIONS: [[f32; 3]; PANELS] = {
    let mut p = [[0.0; 3]; PANELS];
    let mut i = 0;
    while i < PANELS {
        p[i] = [4.0, 0.05, 2.0 + 4.0 * i as f32];
        i += 1;
    }
    p
};

/// The compiled-in terrain, validated (header, checksum, archive, tree): do
/// it once at start-up and keep the view.
///
/// # Errors
/// What [`BvhView::from_bytes`] finds; a blob baked by another version of
/// srdh-core is refused, for example.
pub fn terrain() -> Result<BvhView<'static>, BlobError> {
    BvhView::from_bytes(TERRAIN)
}

/// The shadow rays from each panel towards the sun at `hour`.
pub fn panel_rays(hour: f32) -> [Ray; PANELS] {
    // Far enough to leave the terrain: `t` runs from 0 at the panel to 1.
    let to_sun = sun_direction(hour) * 100.0;
    PANEL_POSITIONS.map(|p| Ray::from_vec3(Vec3::from_array(p), to_sun, 0.0, 1.0))
}

/// Which panels the terrain shades from the sun at `hour`.
pub fn shaded(terrain: &BvhView<'_>, hour: f32) -> [bool; PANELS] {
    let mut answers = [false; PANELS];
    // The lengths agree by construction, so this cannot fail.
    let _ = occluded_batch(terrain, &panel_rays(hour), &mut answers);
    answers
}

#[cfg(test)]
mod tests {
    use super::*;
    use srdh_core::blob::BLOB_ALIGN;
    use srdh_core::occluded_brute_force;

    #[test]
    fn the_blob_is_aligned_and_answers_as_brute_force() {
        assert_eq!(TERRAIN.as_ptr() as usize % BLOB_ALIGN, 0);
        let view = terrain().unwrap();
        assert_eq!(view.triangles().len(), 2 * 32 * 32);
        let (mut shaded_count, mut total) = (0, 0);
        for hour in HOURS {
            let answers = shaded(&view, hour as f32);
            for (ray, answer) in panel_rays(hour as f32).iter().zip(answers) {
                assert_eq!(
                    answer,
                    occluded_brute_force(view.triangles(), ray),
                    "{hour}:00 {ray:?}"
                );
                shaded_count += usize::from(answer);
                total += 1;
            }
        }
        assert!(
            0 < shaded_count && shaded_count < total,
            "{shaded_count} of {total}"
        );
    }
}

//! Where the sun is: shared by the firmware and the build script that bakes
//! the terrain for it (which includes this file with `#[path]`).

use srdh_core::glam::{Vec2, Vec3};

/// The first and last hours the panels are read at.
pub const HOURS: core::ops::RangeInclusive<u32> = 7..=17;

/// The unit direction towards the sun at `hour`: rising in the east (+x)
/// at 6, overhead at 12, setting in the west (−x) at 18.
pub fn sun_direction(hour: f32) -> Vec3 {
    let angle = (hour - 6.0) / 12.0 * core::f32::consts::PI;
    Vec2::from_angle(angle).extend(0.0)
}

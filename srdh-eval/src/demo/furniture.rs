//! The room and its furniture, each piece placed in room coordinates.

use std::f32::consts::{FRAC_PI_2, TAU};

use glam::{vec3, Quat, Vec3};

use super::mesh::{
    cloth, cushion, drum_shade_profile, hash01, pillow_bulge, placement, tuft_buttons, tufted_bulge, Cloth,
    Mesh,
};
use super::{ROOM, WINDOW_Y, WINDOW_Z};

/// Floor, ceiling, four walls (the right one with the window opening), a
/// door, skirting boards and a picture above the bed.
pub(super) fn room(m: &mut Mesh) {
    let Vec3 { x: w, y: h, z: d } = ROOM;
    m.rect_y(0.0, (0.0, w), (0.0, d));
    m.rect_y(h, (0.0, w), (0.0, d));
    m.rect_z(0.0, (0.0, w), (0.0, h));
    m.rect_z(d, (0.0, w), (0.0, h));
    m.rect_x(0.0, (0.0, h), (0.0, d));
    // Right wall, around the window opening.
    let (z0, z1) = WINDOW_Z;
    let (y0, y1) = WINDOW_Y;
    m.rect_x(w, (0.0, h), (0.0, z0));
    m.rect_x(w, (0.0, h), (z1, d));
    m.rect_x(w, (0.0, y0), (z0, z1));
    m.rect_x(w, (y1, h), (z0, z1));
    // Skirting boards.
    let (sk, t) = (0.08, 0.012);
    m.cuboid(vec3(0.0, 0.0, 0.0), vec3(w, sk, t));
    m.cuboid(vec3(0.0, 0.0, d - t), vec3(w, sk, d));
    m.cuboid(vec3(0.0, 0.0, t), vec3(t, sk, d - t));
    m.cuboid(vec3(w - t, 0.0, t), vec3(w, sk, d - t));
    // Door in the front wall, behind the camera.
    m.cuboid(vec3(0.35, 0.0, d - 0.04), vec3(1.25, 2.05, d - t));
    m.cuboid(vec3(0.28, 0.0, d - 0.03), vec3(0.35, 2.12, d));
    m.cuboid(vec3(1.25, 0.0, d - 0.03), vec3(1.32, 2.12, d));
    m.cuboid(vec3(0.35, 2.05, d - 0.03), vec3(1.25, 2.12, d));
    m.rod(vec3(1.15, 1.0, d - 0.04), vec3(1.15, 1.0, d - 0.1), 0.01, 10);
    m.rod(vec3(1.15, 1.0, d - 0.1), vec3(1.04, 1.0, d - 0.1), 0.01, 10);
    // A framed picture on the back wall above the headboard.
    let (px, py) = ((1.65, 2.55), (1.55, 2.1));
    m.cuboid(
        vec3(px.0 + 0.04, py.0 + 0.04, 0.002),
        vec3(px.1 - 0.04, py.1 - 0.04, 0.012),
    );
    m.cuboid(vec3(px.0, py.0, 0.002), vec3(px.1, py.0 + 0.04, 0.03));
    m.cuboid(vec3(px.0, py.1 - 0.04, 0.002), vec3(px.1, py.1, 0.03));
    m.cuboid(
        vec3(px.0, py.0 + 0.04, 0.002),
        vec3(px.0 + 0.04, py.1 - 0.04, 0.03),
    );
    m.cuboid(
        vec3(px.1 - 0.04, py.0 + 0.04, 0.002),
        vec3(px.1, py.1 - 0.04, 0.03),
    );
}

/// The window: the opening's reveal through the wall, a frame with a
/// mullion and transom at its outer face, and a sill inside.
pub(super) fn window(m: &mut Mesh) {
    let w = ROOM.x;
    let (z0, z1) = WINDOW_Z;
    let (y0, y1) = WINDOW_Y;
    let depth = 0.2;
    m.rect_y(y0, (w, w + depth), (z0, z1));
    m.rect_y(y1, (w, w + depth), (z0, z1));
    m.rect_z(z0, (w, w + depth), (y0, y1));
    m.rect_z(z1, (w, w + depth), (y0, y1));
    let (fx0, fx1, f) = (w + 0.12, w + 0.17, 0.05);
    m.cuboid(vec3(fx0, y0, z0), vec3(fx1, y0 + f, z1));
    m.cuboid(vec3(fx0, y1 - f, z0), vec3(fx1, y1, z1));
    m.cuboid(vec3(fx0, y0 + f, z0), vec3(fx1, y1 - f, z0 + f));
    m.cuboid(vec3(fx0, y0 + f, z1 - f), vec3(fx1, y1 - f, z1));
    let zm = 0.5 * (z0 + z1);
    m.cuboid(vec3(fx0, y0 + f, zm - 0.02), vec3(fx1, y1 - f, zm + 0.02));
    m.cuboid(vec3(fx0, 1.55, z0 + f), vec3(fx1, 1.59, z1 - f));
    m.cuboid(
        vec3(w - 0.14, y0 - 0.04, z0 - 0.08),
        vec3(w + 0.02, y0, z1 + 0.08),
    );
}

/// Double bed against the back wall: frame, mattress, duvet and a throw,
/// pillows and cushions, and a tufted headboard with a shelf-like top ledge
/// that meets the wall, so the cove light behind it cannot shine straight up.
pub(super) fn bed(m: &mut Mesh) {
    // Frame: side rails, foot rail, slat base, legs.
    m.cuboid(vec3(1.28, 0.12, 0.13), vec3(1.34, 0.32, 2.28));
    m.cuboid(vec3(2.86, 0.12, 0.13), vec3(2.92, 0.32, 2.28));
    m.cuboid(vec3(1.34, 0.12, 2.22), vec3(2.86, 0.32, 2.28));
    m.cuboid(vec3(1.34, 0.26, 0.14), vec3(2.86, 0.3, 2.22));
    for (x, z) in [(1.31, 2.25), (2.89, 2.25), (1.31, 1.2), (2.89, 1.2)] {
        m.lathe(
            vec3(x, 0.0, z),
            &[(0.0, 0.0), (0.03, 0.0), (0.035, 0.12), (0.0, 0.12)],
            16,
        );
    }
    m.cuboid(vec3(1.36, 0.3, 0.15), vec3(2.84, 0.54, 2.2));

    // Headboard: two posts, a panel standing 7 cm off the wall, and a top
    // ledge reaching back to the wall.
    m.cuboid(vec3(1.2, 0.0, 0.04), vec3(1.28, 1.3, 0.14));
    m.cuboid(vec3(2.92, 0.0, 0.04), vec3(3.0, 1.3, 0.14));
    m.cuboid(vec3(1.28, 0.15, 0.07), vec3(2.92, 1.25, 0.12));
    m.cuboid(vec3(1.15, 1.25, 0.0), vec3(3.05, 1.29, 0.2));
    // Tufted padding on the panel's front: local y (thickness) points to +z.
    let pad_half = vec3(0.8, 0.035, 0.5);
    let pad_place = placement(Quat::from_rotation_x(FRAC_PI_2), vec3(2.1, 0.72, 0.12));
    for (u, v) in tuft_buttons() {
        let local = vec3(u * pad_half.x, pad_half.y * tufted_bulge(u, v), v * pad_half.z);
        m.ellipsoid(pad_place(local), vec3(0.012, 0.012, 0.008), 10, 6);
    }
    m.extend_mapped(cushion(pad_half, 56, 32, tufted_bulge), pad_place);

    // Duvet from below the pillows to past the foot, then a throw across the foot.
    cloth(
        m,
        &Cloth {
            top_centre: vec3(2.1, 0.6, 1.395),
            half: [0.78, 0.845],
            hang_x: 0.26,
            hang_z: [0.05, 0.26],
            cells: [112, 112],
            phase: 0.0,
        },
    );
    cloth(
        m,
        &Cloth {
            top_centre: vec3(2.1, 0.615, 2.0),
            half: [0.8, 0.26],
            hang_x: 0.22,
            hang_z: [0.04, 0.22],
            cells: [110, 40],
            phase: 1.3,
        },
    );

    // Two pillows leaning on the headboard, two cushions leaning on them.
    let pillow = || cushion(vec3(0.32, 0.075, 0.21), 40, 28, pillow_bulge);
    let lean = Quat::from_rotation_x(-110f32.to_radians());
    for x in [1.72, 2.48] {
        m.extend_mapped(pillow(), placement(lean, vec3(x, 0.74, 0.34)));
    }
    let small = || cushion(vec3(0.2, 0.06, 0.2), 28, 28, pillow_bulge);
    for (x, yaw) in [(1.9f32, 0.18f32), (2.32, -0.12)] {
        let r = Quat::from_rotation_y(yaw) * Quat::from_rotation_x(-105f32.to_radians());
        m.extend_mapped(small(), placement(r, vec3(x, 0.79, 0.55)));
    }
}

/// A bedside table with two drawers, its left edge at `x0`, back to the wall.
pub(super) fn nightstand(m: &mut Mesh, x0: f32) {
    let (z0, x1) = (0.04, x0 + 0.5);
    let z1 = z0 + 0.44;
    for (x, z) in [
        (x0 + 0.04, z0 + 0.04),
        (x1 - 0.04, z0 + 0.04),
        (x0 + 0.04, z1 - 0.04),
        (x1 - 0.04, z1 - 0.04),
    ] {
        m.lathe(
            vec3(x, 0.0, z),
            &[(0.0, 0.0), (0.016, 0.0), (0.022, 0.1), (0.0, 0.1)],
            12,
        );
    }
    m.cuboid(vec3(x0 + 0.01, 0.1, z0), vec3(x1 - 0.01, 0.53, z1));
    m.cuboid(vec3(x0, 0.53, z0), vec3(x1, 0.56, z1 + 0.02));
    for (ya, yb) in [(0.12, 0.31), (0.33, 0.51)] {
        m.cuboid(vec3(x0 + 0.03, ya, z1), vec3(x1 - 0.03, yb, z1 + 0.018));
        m.ellipsoid(
            vec3(0.5 * (x0 + x1), 0.5 * (ya + yb), z1 + 0.03),
            Vec3::splat(0.016),
            12,
            8,
        );
    }
}

/// Table lamp standing on `base`: a turned vase, a stem, a socket, and a
/// drum shade open at top and bottom held by three spokes. The bulb
/// ([`TABLE_LAMP_LIGHT`]) floats above the socket inside the shade.
pub(super) fn table_lamp(m: &mut Mesh, base: Vec3) {
    let up = |y: f32| base + Vec3::Y * y;
    let vase = [
        (0.0, 0.0),
        (0.085, 0.0),
        (0.095, 0.02),
        (0.105, 0.08),
        (0.095, 0.15),
        (0.06, 0.21),
        (0.03, 0.24),
        (0.03, 0.27),
        (0.0, 0.27),
    ];
    m.lathe(base, &vase, 40);
    m.cylinder(up(0.27), 0.008, 0.15, 12);
    m.cylinder(up(0.42), 0.02, 0.05, 16);
    m.lathe(up(0.34), &drum_shade_profile(0.19, 0.13, 0.26, 0.005), 64);
    for k in 0..3 {
        let a = TAU * k as f32 / 3.0 + 0.4;
        let radial = vec3(a.cos(), 0.0, a.sin());
        m.rod(up(0.43) + radial * 0.02, up(0.36) + radial * 0.175, 0.003, 6);
    }
}

/// Things on the right nightstand: an alarm clock, a book stack, a glass.
pub(super) fn bedside_clutter(m: &mut Mesh, top: Vec3) {
    m.cuboid(top + vec3(0.02, 0.0, -0.12), top + vec3(0.14, 0.09, -0.06));
    m.cylinder(top + vec3(0.08, 0.09, -0.09), 0.01, 0.012, 10);
    for (k, (w, d, h)) in [
        (0.17f32, 0.24f32, 0.035f32),
        (0.15, 0.22, 0.03),
        (0.16, 0.23, 0.04),
    ]
    .into_iter()
    .enumerate()
    {
        let y = top.y + [0.0, 0.035, 0.065][k];
        let c = top + vec3(-0.1, 0.0, 0.04 + 0.01 * k as f32);
        m.cuboid(
            vec3(c.x - 0.5 * w, y, c.z - 0.5 * d),
            vec3(c.x + 0.5 * w, y + h, c.z + 0.5 * d),
        );
    }
    let glass = [
        (0.0, 0.0),
        (0.03, 0.0),
        (0.034, 0.11),
        (0.031, 0.11),
        (0.027, 0.006),
        (0.0, 0.006),
    ];
    m.lathe(top + vec3(0.12, 0.0, 0.1), &glass, 24);
}

/// A pendant lamp: ceiling canopy, cord, a bell shade closed at the top and
/// open at the bottom rim `rim`, and a socket inside. The bulb
/// ([`PENDANT_LIGHT`]) hangs below the socket inside the bell.
pub(super) fn pendant_lamp(m: &mut Mesh, rim: Vec3) {
    let ceiling = vec3(rim.x, ROOM.y, rim.z);
    m.cylinder(ceiling - Vec3::Y * 0.04, 0.06, 0.04, 24);
    m.rod(rim + Vec3::Y * 0.355, ceiling - Vec3::Y * 0.04, 0.004, 8);
    let bell = [
        (0.16, 0.0),
        (0.145, 0.1),
        (0.11, 0.24),
        (0.06, 0.33),
        (0.0, 0.36),
        (0.0, 0.35),
        (0.055, 0.322),
        (0.104, 0.236),
        (0.139, 0.098),
        (0.154, 0.0),
        (0.16, 0.0),
    ];
    m.lathe(rim, &bell, 64);
    m.cylinder(rim + Vec3::Y * 0.25, 0.022, 0.08, 16);
}

/// A two-door wardrobe against the right wall: carcass, hat shelf, hanging
/// rail with clothes on hangers, the left door shut and the right one ajar.
pub(super) fn wardrobe(m: &mut Mesh) {
    let (x0, x1, z0, z1, top, t) = (3.62, ROOM.x, 1.0, 2.2, 2.1, 0.02);
    m.cuboid(vec3(x0, 0.0, z0), vec3(x1, top, z0 + t));
    m.cuboid(vec3(x0, 0.0, z1 - t), vec3(x1, top, z1));
    m.cuboid(vec3(x0, top - t, z0 + t), vec3(x1, top, z1 - t));
    m.cuboid(vec3(x0, 0.08, z0 + t), vec3(x1, 0.08 + t, z1 - t));
    m.cuboid(vec3(x0 + 0.03, 0.0, z0 + t), vec3(x1, 0.08, z1 - t));
    m.cuboid(vec3(x1 - t, 0.1, z0 + t), vec3(x1, top - t, z1 - t));
    m.cuboid(vec3(x0 + 0.02, 1.9, z0 + t), vec3(x1 - t, 1.92, z1 - t));
    let rail_x = 0.5 * (x0 + x1);
    m.rod(vec3(rail_x, 1.8, z0 + t), vec3(rail_x, 1.8, z1 - t), 0.012, 12);
    for k in 0..9 {
        let z = z0 + 0.1 + 0.125 * k as f32;
        let length = 0.6 + 0.5 * hash01(7, k);
        m.rod(vec3(rail_x, 1.74, z), vec3(rail_x, 1.81, z), 0.003, 6);
        m.rod(vec3(x0 + 0.08, 1.72, z), vec3(rail_x, 1.76, z), 0.005, 6);
        m.rod(vec3(x1 - 0.08, 1.72, z), vec3(rail_x, 1.76, z), 0.005, 6);
        m.cuboid(
            vec3(x0 + 0.07, 1.73 - length, z - 0.012),
            vec3(x1 - 0.07, 1.73, z + 0.012),
        );
    }
    // Doors hang in front of the carcass (x just below x0).
    let zm = 0.5 * (z0 + z1);
    m.cuboid(vec3(x0 - t, 0.09, z0), vec3(x0, top, zm - 0.002));
    m.rod(
        vec3(x0 - 0.05, 0.95, zm - 0.05),
        vec3(x0 - 0.05, 1.25, zm - 0.05),
        0.008,
        8,
    );
    let mut door = Mesh::default();
    door.cuboid(vec3(x0 - t, 0.09, zm + 0.002), vec3(x0, top, z1));
    door.rod(
        vec3(x0 - 0.05, 0.95, zm + 0.05),
        vec3(x0 - 0.05, 1.25, zm + 0.05),
        0.008,
        8,
    );
    // Ajar: swung 35° about the hinge at the door's outer corner.
    let hinge = vec3(x0 - t, 0.0, z1);
    let swing = Quat::from_rotation_y(35f32.to_radians());
    m.extend_mapped(door, |p| hinge + swing * (p - hinge));
}

/// A row of books (and the odd box or lying stack) standing on a shelf on
/// the left wall, spines flush with the shelf's `front` edge, between `z0`
/// and `z1`, on a shelf top at height `y`, at most `max_h` tall.
fn book_row(m: &mut Mesh, front: f32, (z0, z1): (f32, f32), y: f32, max_h: f32, seed: u32) {
    let mut z = z0 + 0.005;
    for k in 0.. {
        let r = |n: u32| hash01(seed, 8 * k + n);
        let kind = r(0);
        if kind < 0.08 {
            // A storage box.
            let d = (0.2 + 0.08 * r(3)).min(front - 0.01);
            let (w, h) = (0.16 + 0.1 * r(1), (0.1 + 0.1 * r(2)).min(max_h));
            if z + w > z1 {
                break;
            }
            m.cuboid(vec3(front - d, y, z), vec3(front - 0.005, y + h, z + w));
            z += w + 0.01;
        } else if kind < 0.15 {
            // A short stack of books lying flat.
            let w = 0.17 + 0.05 * r(1);
            if z + w > z1 {
                break;
            }
            let mut top = y;
            for j in 0..2 + (r(2) * 3.0) as u32 {
                let h = 0.025 + 0.025 * hash01(seed ^ 0x5a5a, 8 * k + j);
                let inset = 0.01 * j as f32;
                m.cuboid(
                    vec3(front - 0.2 + inset, top, z + inset),
                    vec3(front - inset, top + h, z + w - inset),
                );
                top += h;
            }
            z += w + 0.01;
        } else {
            let thick = 0.018 + 0.032 * r(1);
            let h = (0.17 + 0.11 * r(2)).min(max_h);
            let d = 0.14 + 0.07 * r(3);
            if z + thick > z1 {
                break;
            }
            m.cuboid(vec3(front - d, y, z), vec3(front, y + h, z + thick));
            z += thick + 0.002 + if r(4) < 0.1 { 0.04 + 0.05 * r(5) } else { 0.0 };
        }
    }
}

/// A tall bookcase against the left wall, five shelves full of books.
pub(super) fn bookcase(m: &mut Mesh) {
    let (d, z0, z1, top, t) = (0.34, 0.85, 1.85, 1.95, 0.02);
    m.cuboid(vec3(0.0, 0.0, z0), vec3(d, top, z0 + t));
    m.cuboid(vec3(0.0, 0.0, z1 - t), vec3(d, top, z1));
    m.cuboid(vec3(0.0, 0.0, z0 + t), vec3(0.01, top, z1 - t));
    m.cuboid(vec3(0.0, top - t, z0 + t), vec3(d, top, z1 - t));
    m.cuboid(vec3(d - 0.02, 0.0, z0 + t), vec3(d, 0.06, z1 - t));
    let shelves = [0.06, 0.42, 0.78, 1.14, 1.5, top - t];
    for (i, pair) in shelves.windows(2).enumerate() {
        let (y, next) = (pair[0], pair[1]);
        m.cuboid(vec3(0.01, y, z0 + t), vec3(d, y + t, z1 - t));
        book_row(
            m,
            d - 0.01,
            (z0 + t, z1 - t),
            y + t,
            next - y - t - 0.02,
            i as u32,
        );
    }
    // On top: two boxes and a globe on a stand.
    m.cuboid(vec3(0.04, top, z0 + 0.05), vec3(0.3, top + 0.18, z0 + 0.35));
    m.cuboid(vec3(0.06, top + 0.18, z0 + 0.08), vec3(0.28, top + 0.3, z0 + 0.3));
    m.lathe(
        vec3(0.17, top, z1 - 0.2),
        &[(0.0, 0.0), (0.07, 0.0), (0.02, 0.03), (0.01, 0.1), (0.0, 0.1)],
        24,
    );
    m.ellipsoid(vec3(0.17, top + 0.22, z1 - 0.2), Vec3::splat(0.13), 32, 20);
}

/// A writing desk against the left wall, with a drawer pedestal, a monitor,
/// a keyboard, a mug and papers.
pub(super) fn desk(m: &mut Mesh) {
    let (d, z0, z1, y) = (0.7, 2.45, 3.85, 0.72);
    m.cuboid(vec3(0.0, y, z0), vec3(d, y + 0.03, z1));
    m.cuboid(vec3(d - 0.05, 0.0, z0 + 0.01), vec3(d - 0.01, y, z0 + 0.05));
    m.cuboid(vec3(0.01, 0.0, z0 + 0.01), vec3(0.05, y, z0 + 0.05));
    m.cuboid(vec3(0.02, 0.3, z0 + 0.05), vec3(0.04, y, 3.38));
    m.cuboid(vec3(0.02, 0.0, 3.38), vec3(d - 0.02, y, z1 - 0.01));
    for (ya, yb) in [(0.03, 0.3), (0.32, 0.5), (0.52, 0.7)] {
        m.cuboid(vec3(d - 0.02, ya, 3.4), vec3(d, yb, z1 - 0.03));
        m.rod(
            vec3(d, 0.5 * (ya + yb), 3.55),
            vec3(d + 0.025, 0.5 * (ya + yb), 3.55),
            0.008,
            8,
        );
        m.rod(
            vec3(d + 0.025, 0.5 * (ya + yb), 3.55),
            vec3(d + 0.025, 0.5 * (ya + yb), 3.7),
            0.008,
            8,
        );
        m.rod(
            vec3(d, 0.5 * (ya + yb), 3.7),
            vec3(d + 0.025, 0.5 * (ya + yb), 3.7),
            0.008,
            8,
        );
    }
    let top = y + 0.03;
    m.cuboid(vec3(0.12, top, 2.85), vec3(0.3, top + 0.01, 3.05));
    m.cuboid(vec3(0.17, top + 0.01, 2.93), vec3(0.2, top + 0.2, 2.97));
    m.cuboid(vec3(0.2, top + 0.12, 2.68), vec3(0.23, top + 0.45, 3.22));
    m.cuboid(vec3(0.36, top, 2.72), vec3(0.52, top + 0.02, 3.18));
    let mug = [
        (0.0, 0.0),
        (0.04, 0.0),
        (0.042, 0.095),
        (0.037, 0.095),
        (0.035, 0.008),
        (0.0, 0.008),
    ];
    m.lathe(vec3(0.48, top, 3.5), &mug, 24);
    m.rod(
        vec3(0.48, top + 0.025, 3.54),
        vec3(0.48, top + 0.075, 3.54),
        0.006,
        6,
    );
    for k in 0..6 {
        let dz = 0.01 * hash01(11, k);
        m.cuboid(
            vec3(0.3, top + 0.003 * k as f32, 3.6 + dz),
            vec3(0.6, top + 0.003 * (k + 1) as f32, 3.81 + dz),
        );
    }
}

/// A spindle-back chair in local coordinates: seat centre over the origin,
/// front facing -x (towards the desk), back on the +x side.
pub(super) fn chair() -> Mesh {
    let mut m = Mesh::default();
    let seat = 0.44;
    m.cuboid(vec3(-0.22, seat, -0.22), vec3(0.22, seat + 0.03, 0.22));
    let pad = cushion(vec3(0.2, 0.03, 0.2), 24, 24, pillow_bulge);
    m.extend_mapped(pad, |p| p + vec3(0.0, seat + 0.035, 0.0));
    // Splayed legs: their feet are cut square to the leg, so lift them 2 mm
    // to keep the tilted foot above the floor.
    let legs = [(-1.0, -1.0), (-1.0, 1.0), (1.0, 1.0), (1.0, -1.0)].map(|(sx, sz)| {
        (
            vec3(0.19 * sx, seat, 0.19 * sz),
            vec3(0.21 * sx, 0.002, 0.21 * sz),
        )
    });
    for (top, foot) in legs {
        m.rod(foot, top, 0.017, 12);
    }
    for k in 0..4 {
        let (a, b) = (
            legs[k].1.lerp(legs[k].0, 0.35),
            legs[(k + 1) % 4].1.lerp(legs[(k + 1) % 4].0, 0.35),
        );
        m.rod(a, b, 0.01, 10);
    }
    for sz in [-0.19, 0.19] {
        m.rod(vec3(0.19, seat + 0.03, sz), vec3(0.25, 0.98, sz), 0.017, 12);
    }
    m.rod(vec3(0.245, 0.93, -0.21), vec3(0.245, 0.93, 0.21), 0.025, 16);
    for k in 0..5 {
        let z = -0.12 + 0.06 * k as f32;
        m.rod(vec3(0.19, seat + 0.03, z), vec3(0.243, 0.91, z), 0.008, 10);
    }
    m
}

/// Two wall shelves above the desk, with brackets, books and boxes.
pub(super) fn wall_shelves(m: &mut Mesh) {
    let (d, z0, z1, t) = (0.24, 2.5, 3.8, 0.025);
    for (i, y) in [1.32f32, 1.7].into_iter().enumerate() {
        m.cuboid(vec3(0.0, y, z0), vec3(d, y + t, z1));
        for z in [z0 + 0.15, z1 - 0.15] {
            m.cuboid(vec3(0.0, y - 0.15, z - 0.01), vec3(0.02, y, z + 0.01));
            m.cuboid(vec3(0.02, y - 0.02, z - 0.01), vec3(d - 0.04, y, z + 0.01));
        }
        book_row(m, d - 0.005, (z0 + 0.02, z1 - 0.02), y + t, 0.3, 10 + i as u32);
    }
}

/// A rug under the foot of the bed: a gently raised pile with a diamond
/// pattern, its edge sloping down to just above the floor, fringed at both
/// ends.
pub(super) fn rug(m: &mut Mesh) {
    let (x0, x1, z0, z1) = (1.0, 3.2, 1.3, 3.5);
    m.grid(80, 72, false, |s, t| {
        let (x, z) = (x0 + (x1 - x0) * s, z0 + (z1 - z0) * t);
        let rim = ((x - x0).min(x1 - x).min(z - z0).min(z1 - z) / 0.03).min(1.0);
        let rim = 1.0 - (1.0 - rim).powi(2);
        let pattern = ((x - x0) * 28.0).cos() * ((z - z0) * 28.0).cos();
        vec3(x, 0.002 + rim * (0.01 + 0.0025 * pattern), z)
    });
    for z in [z0, z1] {
        let out = if z == z0 { -1.0 } else { 1.0 };
        for k in 0..44 {
            let x = x0 + 0.03 + 0.0495 * k as f32;
            let (za, zb) = (z, z + out * (0.05 + 0.02 * hash01(13, k)));
            m.cuboid(vec3(x, 0.0005, za.min(zb)), vec3(x + 0.008, 0.0035, za.max(zb)));
        }
    }
}

/// Two pleated curtains beside the window, on a rod with finials.
pub(super) fn curtains(m: &mut Mesh) {
    let w = ROOM.x;
    for (z0, z1, phase) in [(2.6f32, 3.15f32, 0.0f32), (3.95, 4.5, 1.9)] {
        m.grid(36, 56, false, |s, t| {
            let z = z0 + (z1 - z0) * s;
            let y = 0.03 + 2.39 * t;
            let pleat = 0.5 + 0.5 * (TAU * 5.0 * s + phase).sin();
            // The hem swings out a little further than the gathered top.
            vec3(w - 0.05 - 0.07 * pleat - 0.03 * (1.0 - t), y, z)
        });
    }
    m.rod(vec3(w - 0.09, 2.45, 2.5), vec3(w - 0.09, 2.45, 4.55), 0.012, 12);
    for z in [2.5, 4.55] {
        m.ellipsoid(vec3(w - 0.09, 2.45, z), Vec3::splat(0.025), 12, 8);
        m.rod(
            vec3(w - 0.09, 2.45, z + if z < 3.0 { 0.1 } else { -0.1 }),
            vec3(w, 2.45, z),
            0.008,
            8,
        );
    }
}

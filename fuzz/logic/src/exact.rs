//! An independent reference for the triangle test: exact integer arithmetic
//! on the original `f32` coordinates (every finite `f32` is an integer
//! multiple of 2⁻¹⁴⁹), so it shares no rounding, no shear and no code with
//! `Triangle::intersect`.

use num_bigint::BigInt;
use num_traits::{Signed, ToPrimitive, Zero};
use srdh_core::{Ray, Triangle};

/// What exact arithmetic says of a segment and a triangle (or a soup).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exact {
    /// The segment meets the triangle, edges included, and the f32 test must agree.
    Hit,
    /// It does not, and the f32 test must agree.
    Miss,
    /// It passes within [`EDGE_MARGIN`] of an edge or [`T_MARGIN`] of an
    /// end, or the triangle is degenerate: rounding may decide either way.
    /// Or a vertex − origin difference exceeds `f32::MAX`, where the box test
    /// overflows and may lose the hit, or a direction component is
    /// subnormal, which the tests take as zero (f32's limits, in the
    /// docs/blob.md, "Where answers are exact").
    Near,
}

/// Relative margin, in units of `f32`'s rounding error, around an edge in
/// which the watertight single-precision test may legitimately differ from
/// exact arithmetic (its sheared coordinates carry a few roundings each).
pub const EDGE_MARGIN: f64 = 256.0 * f32::EPSILON as f64;
/// Relative margin around `tmin` and `tmax` for the double-precision `t`.
pub const T_MARGIN: f64 = 1e-9;

/// `x` as an integer count of 2⁻¹⁴⁹ (`x` finite).
fn fixed(x: f32) -> BigInt {
    let bits = x.to_bits();
    let exponent = (bits >> 23) & 0xff;
    let mantissa = bits & 0x7f_ffff;
    let (m, shift) = if exponent == 0 {
        (mantissa, 0)
    } else {
        (mantissa | 0x80_0000, exponent - 1)
    };
    let value = BigInt::from(m) << shift;
    if bits >> 31 == 1 {
        -value
    } else {
        value
    }
}

type V = [BigInt; 3];

fn point(p: [f32; 3]) -> V {
    p.map(fixed)
}

fn sub(a: &V, b: &V) -> V {
    [&a[0] - &b[0], &a[1] - &b[1], &a[2] - &b[2]]
}

fn cross(a: &V, b: &V) -> V {
    [
        &a[1] * &b[2] - &a[2] * &b[1],
        &a[2] * &b[0] - &a[0] * &b[2],
        &a[0] * &b[1] - &a[1] * &b[0],
    ]
}

fn dot(a: &V, b: &V) -> BigInt {
    &a[0] * &b[0] + &a[1] * &b[1] + &a[2] * &b[2]
}

/// `n / d` to about double precision, whatever their sizes (`d != 0`).
fn ratio(n: &BigInt, d: &BigInt) -> f64 {
    let bits = n.bits().max(d.bits());
    let shift = bits.saturating_sub(900);
    let (n, d) = (n >> shift, d >> shift);
    n.to_f64().unwrap_or(f64::NAN) / d.to_f64().unwrap_or(f64::NAN)
}

/// Whether the segment `origin + t·dir`, `tmin <= t <= tmax`, meets
/// `triangle` (edges and vertices included), by exact arithmetic: Möller and
/// Trumbore's barycentric form with every product kept whole. A degenerate
/// ray (`Ray::is_traceable`) misses; a ray in the triangle's plane is
/// [`Exact::Near`], since the f32 test calls it a miss.
#[must_use]
pub fn segment_meets_triangle(triangle: &Triangle, ray: &Ray) -> Exact {
    if !ray.is_traceable() || !triangle.is_finite() {
        return Exact::Miss;
    }
    let wide = |p: [f32; 3]| p.map(f64::from);
    let (ow, dw) = (wide(ray.origin), wide(ray.dir));
    let m = triangle
        .v
        .iter()
        .flat_map(|vertex| (0..3).map(move |k| (f64::from(vertex[k]) - ow[k]).abs()))
        .fold(0.0, f64::max);
    if m > f64::from(f32::MAX) {
        return Exact::Near;
    }
    // A subnormal direction component's `1/d` overflows f32: the box and
    // triangle tests take it as zero (docs/blob.md, "Where answers are exact"), which moves the
    // segment once `t` is large enough to make it count.
    if ray.dir.iter().any(|d| d.is_subnormal()) {
        return Exact::Near;
    }
    let [a, b, c] = triangle.v.map(point);
    let (o, d) = (point(ray.origin), point(ray.dir));
    let (e1, e2, s) = (sub(&b, &a), sub(&c, &a), sub(&o, &a));
    let p = cross(&d, &e2);
    let mut det = dot(&e1, &p);
    if det.is_zero() {
        return Exact::Near;
    }
    let q = cross(&s, &e1);
    let (mut u, mut v, mut t) = (dot(&s, &p), dot(&d, &q), dot(&e2, &q));
    if det.is_negative() {
        (det, u, v, t) = (-det, -u, -v, -t);
    }
    let w = &det - &u - &v;
    // t = t / det; the bounds are counts of 2⁻¹⁴⁹ too, so compare t·2¹⁴⁹.
    let scaled_t = &t << 149u32;
    let above_min =
        ray.tmin == f32::NEG_INFINITY || (ray.tmin.is_finite() && scaled_t >= fixed(ray.tmin) * &det);
    let below_max = ray.tmax == f32::INFINITY || (ray.tmax.is_finite() && scaled_t <= fixed(ray.tmax) * &det);

    // The margins, in double: the f32 test's edge functions err by about
    // ε·M² (M the largest |vertex − origin| coordinate) against a sum of
    // |det|/|dir|∞, so a barycentric weight is unsure within ε·M²·|dir|∞/|det|.
    let d_inf = dw.iter().fold(0.0f64, |acc, x| acc.max(x.abs()));
    // det is in units of 2⁻⁴⁴⁷ (three factors of 2⁻¹⁴⁹).
    let det_real = ratio(&det, &(BigInt::from(1) << 447u32));
    let edge = EDGE_MARGIN * m * m * d_inf / det_real;
    let near_edge = [&u, &v, &w].iter().any(|x| ratio(x, &det).abs() <= edge);
    let t_real = ratio(&t, &det);
    // |normal|·M/|normal·dir| bounds how far t moves per unit of error in the
    // hit point's distance from the plane.
    let [va, vb, vc] = triangle.v.map(wide);
    let e = |p: [f64; 3], q: [f64; 3]| [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
    let (f1, f2) = (e(vb, va), e(vc, va));
    let normal = [
        f1[1] * f2[2] - f1[2] * f2[1],
        f1[2] * f2[0] - f1[0] * f2[2],
        f1[0] * f2[1] - f1[1] * f2[0],
    ];
    let normal_len = normal.iter().map(|x| x * x).sum::<f64>().sqrt();
    let t_scale = m * normal_len / det_real + t_real.abs();
    let near_end = |bound: f32| bound.is_finite() && (t_real - f64::from(bound)).abs() <= T_MARGIN * t_scale;
    let inside = !u.is_negative() && !v.is_negative() && !w.is_negative();
    if !edge.is_finite() || near_edge || (inside && (near_end(ray.tmin) || near_end(ray.tmax))) {
        return Exact::Near;
    }
    if inside && above_min && below_max {
        Exact::Hit
    } else {
        Exact::Miss
    }
}

/// [`segment_meets_triangle`] over a soup: a [`Exact::Hit`] anywhere
/// decides; else any [`Exact::Near`] leaves it undecided.
#[must_use]
pub fn segment_meets_soup(soup: &[Triangle], ray: &Ray) -> Exact {
    let mut answer = Exact::Miss;
    for triangle in soup {
        match segment_meets_triangle(triangle, ray) {
            Exact::Hit => return Exact::Hit,
            Exact::Near => answer = Exact::Near,
            Exact::Miss => {}
        }
    }
    answer
}

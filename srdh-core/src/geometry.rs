//! Rays, triangles, and the two intersection tests traversal is made of.

use crate::{Kernel, Node};
use bytemuck::{Pod, Zeroable};
use glam::{Vec3, Vec3A, Vec3Swizzles};

/// A ray segment: points `origin + t·dir` with `tmin <= t <= tmax`.
///
/// 32 bytes, `#[repr(C)]`, `Pod`: exactly one record of a `*.rays` file, so a
/// mapped ray file is a `&[Ray]` with no copy. `dir` need not be unit length.
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Ray {
    /// Ray origin.
    pub origin: [f32; 3],
    /// Smallest accepted hit parameter (inclusive).
    pub tmin: f32,
    /// Ray direction; need not be normalised.
    pub dir: [f32; 3],
    /// Largest accepted hit parameter (inclusive).
    pub tmax: f32,
}

const _: () = assert!(core::mem::size_of::<Ray>() == 32);

impl Ray {
    /// A ray from `origin` along `dir`, accepting `tmin <= t <= tmax`.
    #[inline]
    #[must_use]
    pub const fn new(origin: [f32; 3], dir: [f32; 3], tmin: f32, tmax: f32) -> Ray {
        Ray {
            origin,
            tmin,
            dir,
            tmax,
        }
    }

    /// Whether the ray describes a non-empty segment that can be traced.
    ///
    /// A ray is *degenerate*, and never occluded, when its origin or direction
    /// has a NaN or infinite component, its direction is the zero vector,
    /// `tmin` or `tmax` is NaN, or `tmin > tmax`. Infinite `tmin`/`tmax` are
    /// allowed (`tmax = +inf` is an unbounded ray).
    #[inline]
    #[must_use]
    pub fn is_traceable(&self) -> bool {
        let o = Vec3A::from_array(self.origin);
        let d = Vec3A::from_array(self.dir);
        o.is_finite() && d.is_finite() && d != Vec3A::ZERO && self.tmin <= self.tmax
    }
}

/// A triangle: three vertices, 36 bytes, `#[repr(C)]`, `Pod`.
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Triangle {
    /// The vertices, in the winding order of the source mesh.
    pub v: [[f32; 3]; 3],
}

const _: () = assert!(core::mem::size_of::<Triangle>() == 36);

impl Triangle {
    /// A triangle from its three vertices.
    #[inline]
    #[must_use]
    pub const fn new(v0: [f32; 3], v1: [f32; 3], v2: [f32; 3]) -> Triangle {
        Triangle { v: [v0, v1, v2] }
    }

    /// Componentwise minimum of the vertices.
    #[inline]
    #[must_use]
    pub fn min(&self) -> [f32; 3] {
        let [a, b, c] = self.v.map(Vec3A::from_array);
        a.min(b).min(c).to_array()
    }

    /// Componentwise maximum of the vertices.
    #[inline]
    #[must_use]
    pub fn max(&self) -> [f32; 3] {
        let [a, b, c] = self.v.map(Vec3A::from_array);
        a.max(b).max(c).to_array()
    }

    /// Whether every coordinate is finite.
    #[inline]
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.v.iter().flatten().all(|x| x.is_finite())
    }

    /// The hit parameter `t` of `ray` on this triangle within
    /// `[ray.tmin, ray.tmax]`, edges and vertices included.
    ///
    /// Watertight (Woop, Benthin & Wald, JCGT 2013): a ray through a shared
    /// edge or vertex of a closed mesh hits at least one of the triangles that
    /// share it. Degenerate (zero-area) triangles and rays in the triangle's
    /// plane never hit.
    ///
    /// A hit also requires the segment to touch the triangle's own bounding
    /// box by [`PreparedRay::hits_box`]. The computed `t` can be off by much
    /// more than the box test's rounding (grazing rays, origins on the plane),
    /// and the box test is monotone in the box, so this makes a BVH whose
    /// boxes contain their triangles give exactly the answer of testing every
    /// triangle.
    #[inline]
    #[must_use]
    pub fn intersect(&self, ray: &PreparedRay) -> Option<f32> {
        let s = &ray.shear;
        let o = ray.origin();
        let a = Vec3A::from_array(self.v[0]) - o;
        let b = Vec3A::from_array(self.v[1]) - o;
        let c = Vec3A::from_array(self.v[2]) - o;
        let [a, b, c] = s.frame.permute([a, b, c]);
        // Shear and scale: `x − sx·z` and `y − sy·z`, one product and one
        // difference per value, as the scalar form rounds them.
        let shear = |v: Vec3A| v - s.scale * Vec3A::splat(v.z);
        let (a, b, c) = (shear(a), shear(b), shear(c));
        let (ax, ay, bx, by, cx, cy) = (a.x, a.y, b.x, b.y, c.x, c.y);
        let (u, v, w) = (cx * by - cy * bx, ax * cy - ay * cx, bx * ay - by * ax);
        // Rounding is monotonic, so a finite nonzero edge function has its
        // exact sign. A zero (on an edge) or a non-finite one (an overflow
        // near f32's limit) is decided again in double: see `edge_signs_wide`.
        // In integers: |x|'s bits minus one are below those of f32::MAX
        // exactly when x is finite and nonzero.
        let unsure = |x: f32| (x.to_bits() & 0x7fff_ffff).wrapping_sub(1) >= f32::MAX.to_bits();
        let inside = if unsure(u) | unsure(v) | unsure(w) {
            edge_signs_wide(s, o, &self.v, [a, b, c])
        } else {
            // All nonzero: inside when the three sign bits agree.
            (u.to_bits() ^ v.to_bits()) | (u.to_bits() ^ w.to_bits()) < 0x8000_0000
        };
        if !inside {
            return None;
        }
        // The edge tests decided *whether* the line meets the triangle; the
        // hit parameter comes from the plane equation in double precision,
        // where the vertex-minus-origin differences are exact (for
        // coordinates within 2²⁹ of each other in magnitude) and cannot
        // overflow. So a hit at
        // exactly `tmin` or `tmax` (an origin on the triangle's plane, say) is
        // decided as an exact evaluation decides it, not by the rounding of
        // the sheared frame. Only triangles that pass the edge tests get here.
        let wide = |p: [f32; 3]| Vec3::from_array(p).as_dvec3();
        let origin = ray.origin().as_dvec3();
        let (a, b, c) = (
            wide(self.v[0]) - origin,
            wide(self.v[1]) - origin,
            wide(self.v[2]) - origin,
        );
        let normal = (b - a).cross(c - a);
        let denominator = normal.dot(ray.dir.as_dvec3());
        if denominator == 0.0 || !denominator.is_finite() {
            return None;
        }
        let t = normal.dot(a) / denominator;
        // A NaN `t` fails the range test: no hit. The triangle's own box test
        // makes the answer exactly that of a tree whose boxes contain their
        // triangles (the box test is monotone in the box).
        (t >= f64::from(ray.tmin) && t <= f64::from(ray.tmax) && ray.hits_box(&self.min(), &self.max()))
            .then_some(t as f32)
    }
}

/// The line meets the triangle when the three edge functions do not have
/// strictly opposite signs (a zero is on an edge, edges count). All three
/// zero means a degenerate triangle or a ray in its plane: no hit. Written so
/// that a NaN fails every comparison and so never counts as on an edge.
#[inline]
fn edge_signs_agree<T: PartialOrd + Default>(u: T, v: T, w: T) -> bool {
    let zero = T::default();
    let all_non_negative = u >= zero && v >= zero && w >= zero;
    let all_non_positive = u <= zero && v <= zero && w <= zero;
    (all_non_negative || all_non_positive) && !(u == zero && v == zero && w == zero)
}

/// The edge test in double, for a triangle on whose edge the ray passes or
/// whose single-precision edge functions overflowed. A vertex whose sheared
/// `f32` coordinates `sheared` are finite keeps them, so a triangle that
/// shares its edge and stays in single precision decides that edge alike
/// (products of `f32` values are exact in `f64`); a vertex whose `f32`
/// coordinates overflowed is sheared again in double from its original
/// coordinates, where nothing overflows (|x| ≤ 2·f32::MAX, products below
/// 2³⁰⁰). The edge functions are then finite, and their signs watertight as
/// in single precision, since each vertex is mapped the same way in every
/// triangle.
#[cold]
#[inline(never)]
fn edge_signs_wide(s: &Shear, origin: Vec3A, vertices: &[[f32; 3]; 3], sheared: [Vec3A; 3]) -> bool {
    let [sx, sy, _] = s.scale.to_array().map(f64::from);
    let wide = |vertex: &[f32; 3], sheared: Vec3A| -> (f64, f64) {
        if sheared.x.is_finite() && sheared.y.is_finite() {
            return (f64::from(sheared.x), f64::from(sheared.y));
        }
        let d = Vec3::from_array(*vertex).as_dvec3() - Vec3::from(origin).as_dvec3();
        let [d] = s.frame.permute([d]);
        (d.x - sx * d.z, d.y - sy * d.z)
    };
    let (ax, ay) = wide(&vertices[0], sheared[0]);
    let (bx, by) = wide(&vertices[1], sheared[1]);
    let (cx, cy) = wide(&vertices[2], sheared[2]);
    edge_signs_agree(cx * by - cy * bx, ax * cy - ay * cx, bx * ay - by * ax)
}

/// The per-ray constants of the watertight triangle test.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Shear {
    frame: Frame,
    /// `(sx, sy, 0)`: `sx = d[kx]·(1/d[kz])`, `sy = d[ky]·(1/d[kz])`.
    scale: Vec3A,
}

/// The axes `(kx, ky, kz)` of the ray's frame, by name: `kz` is the
/// direction's dominant axis, and `kx`, `ky` follow it cyclically, swapped
/// when `d[kz] < 0` (which keeps the winding, so the edge tests accept both
/// orientations alike).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Frame {
    Xyz,
    Yzx,
    Zxy,
    Yxz,
    Zyx,
    Xzy,
}

impl Frame {
    /// The frame of a direction whose dominant axis is `kz`, negative there
    /// or not.
    fn new(kz: usize, negative: bool) -> Frame {
        match (kz, negative) {
            (0, false) => Frame::Yzx,
            (0, true) => Frame::Zyx,
            (1, false) => Frame::Zxy,
            (1, true) => Frame::Xzy,
            (_, false) => Frame::Xyz,
            (_, true) => Frame::Yxz,
        }
    }

    /// Each vector in the frame's order, `(v[kx], v[ky], v[kz])`, by
    /// constant swizzles (a lane indexed at run time costs a trip through
    /// memory) and one branch for all of them, which goes the same way for
    /// every triangle of a ray.
    #[inline(always)]
    fn permute<V: Vec3Swizzles + Copy, const N: usize>(self, vs: [V; N]) -> [V; N] {
        match self {
            Frame::Xyz => vs,
            Frame::Yzx => vs.map(|v| v.yzx()),
            Frame::Zxy => vs.map(|v| v.zxy()),
            Frame::Yxz => vs.map(|v| v.yxz()),
            Frame::Zyx => vs.map(|v| v.zyx()),
            Frame::Xzy => vs.map(|v| v.xzy()),
        }
    }
}

/// The table of [`PreparedRay::right_first`]: bit `axis << 2 | kernel`, for
/// a ray whose direction signs are `negative_bits`.
const fn right_first_bits(negative_bits: u32) -> u32 {
    let mut bits = 0;
    let mut axis = 0;
    while axis < 3 {
        let negative = (negative_bits >> axis) & 1 != 0;
        let mut k = 0;
        while k < Kernel::ALL.len() {
            let kernel = Kernel::ALL[k];
            bits |= (kernel.right_first(negative) as u32) << (axis << 2 | kernel as u32);
            k += 1;
        }
        axis += 1;
    }
    bits
}

/// [`right_first_bits`] of each of the eight sign patterns, made at compile
/// time: one load per ray instead of twelve kernel evaluations.
const RIGHT_FIRST_TABLES: [u32; 8] = {
    let mut tables = [0; 8];
    let mut signs = 0;
    while signs < 8 {
        tables[signs] = right_first_bits(signs as u32);
        signs += 1;
    }
    tables
};

/// `2·γ(3)` with `γ(n) = n·ε / (1 − n·ε)`, `ε = 2⁻²⁴`: widening the far
/// slab distance by this relative amount makes the box test conservative
/// against rounding (Ize, "Robust BVH Ray Traversal", JCGT 2013). The near
/// distance is lowered by the same amount, because it is also compared with
/// `tmax`, against the triangle test's own rounded `t`: a hit at `t = tmax`
/// on a box face must not be culled. So a box never rejects a ray that hits a
/// triangle inside it.
pub(crate) const WIDEN: f32 = 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// Four `f32` lanes, 16-byte aligned, for one aligned SIMD load: `x, y, z`
/// and a lane no test reads ([`UNREAD_LANE`]).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
struct Lanes([f32; 4]);

/// The fourth lane of a ray's origin and inverse direction. The box test
/// loads a node's corners as four lanes, and the fourth holds the node's
/// index or meta word: a small integer, so a subnormal `f32`. With 0 here
/// `(word − 0)·0` computes a subnormal on every box test, which x86 cores
/// may finish in a slow microcode assist; with 1 the lane is `(word − 1)·1
/// = −1`, never subnormal. The same instructions, and on an
/// AMD EPYC (Zen 3) `srdh trace` ran 1.6–2.6× the rays per second
/// (docs/results.md, "What made the traversal loop faster").
const UNREAD_LANE: f32 = 1.0;

/// The widening of [`WIDEN`] as one product per extreme, for rays with
/// `tmin >= 0` (shadow rays, primary rays): `1 ∓ 2⁻²⁰`, exact in `f32`.
/// With `u = 2⁻²⁴`, the product's own rounding leaves at least `15u` of
/// relative widening where the two-step form gives at most `7u`, so this
/// form accepts every ray the general one accepts (and a few more within
/// rounding): it is as conservative, with a shorter dependency chain.
pub(crate) const NEAR_SCALE: f32 = 1.0 - 8.0 * f32::EPSILON;
pub(crate) const FAR_SCALE: f32 = 1.0 + 8.0 * f32::EPSILON;

/// A ray with everything the box and triangle tests need precomputed once.
#[derive(Clone, Copy, Debug)]
pub struct PreparedRay {
    origin: Lanes,
    dir: Vec3A,
    /// `1/dir` per axis, except that an infinite quotient (a zero or
    /// subnormal direction component) is `+inf` whatever its sign: for the
    /// slab test such an axis is the closed slab `min <= origin <= max`
    /// either way, and a single sign makes the min/max form exact (see
    /// `hits_bounds`).
    inv_dir: Lanes,
    /// Bit `a` is set when the direction on axis `a` has its sign bit set,
    /// for the kernels.
    negative_bits: u32,
    /// Bit `meta & 0b1111` of an inner node (its kernel axis and kernel) says
    /// whether that node visits its right child first for this ray.
    right_first_bits: u32,
    tmin: f32,
    tmax: f32,
    shear: Shear,
    traceable: bool,
}

impl PreparedRay {
    /// Precompute the constants of `ray`. Never fails: a degenerate ray (see
    /// [`Ray::is_traceable`]) is prepared too and misses everything.
    #[inline]
    #[must_use]
    pub fn new(ray: &Ray) -> PreparedRay {
        let traceable = ray.is_traceable();
        let dir = Vec3A::from_array(ray.dir);
        let negative_bits = (ray.dir[0].is_sign_negative() as u32)
            | (ray.dir[1].is_sign_negative() as u32) << 1
            | (ray.dir[2].is_sign_negative() as u32) << 2;
        // The dominant axis becomes z.
        let kz = dir.abs().max_position();
        let frame = Frame::new(kz, dir[kz] < 0.0);
        let [d] = frame.permute([dir]);
        let sz = 1.0 / d.z;
        let shear = Shear {
            frame,
            scale: Vec3A::new(d.x * sz, d.y * sz, 0.0),
        };
        let slab_inverse = |d: f32| {
            let inv = 1.0 / d;
            if inv.is_infinite() {
                f32::INFINITY
            } else {
                inv
            }
        };
        let [ox, oy, oz] = ray.origin;
        let [dx, dy, dz] = ray.dir;
        PreparedRay {
            origin: Lanes([ox, oy, oz, UNREAD_LANE]),
            dir,
            inv_dir: Lanes([slab_inverse(dx), slab_inverse(dy), slab_inverse(dz), UNREAD_LANE]),
            negative_bits,
            right_first_bits: RIGHT_FIRST_TABLES[(negative_bits & 0b111) as usize],
            tmin: ray.tmin,
            tmax: ray.tmax,
            shear,
            traceable,
        }
    }

    /// The origin as a vector (its fourth lane is zero).
    #[inline(always)]
    fn origin(&self) -> Vec3A {
        let [x, y, z, _] = self.origin.0;
        Vec3A::new(x, y, z)
    }

    /// The slab test's origin and `1/d` (see `inv_dir`), axes x, y, z.
    #[inline(always)]
    pub(crate) fn slab_constants(&self) -> ([f32; 3], [f32; 3]) {
        let ([ox, oy, oz, _], [ix, iy, iz, _]) = (self.origin.0, self.inv_dir.0);
        ([ox, oy, oz], [ix, iy, iz])
    }

    /// The smallest accepted hit parameter.
    #[inline(always)]
    pub(crate) fn tmin(&self) -> f32 {
        self.tmin
    }

    /// The largest accepted hit parameter.
    #[inline(always)]
    pub(crate) fn tmax(&self) -> f32 {
        self.tmax
    }

    /// Whether the ray can hit anything at all (see [`Ray::is_traceable`]).
    #[inline]
    #[must_use]
    pub fn is_traceable(&self) -> bool {
        self.traceable
    }

    /// Bit `a` is set when the direction's component on axis `a` has its sign
    /// bit set (so `-0.0` counts as negative).
    #[inline]
    #[must_use]
    pub fn negative_bits(&self) -> u32 {
        self.negative_bits
    }

    /// Whether an inner node whose `meta` is `meta` visits its right child
    /// first for this ray (one shift: its kernel for every kernel and axis,
    /// tabled once per ray).
    #[inline(always)]
    pub(crate) fn right_first(&self, meta: u32) -> u32 {
        (self.right_first_bits >> (meta & 0b1111)) & 1
    }

    /// Whether the segment `[tmin, tmax]` touches the box `[min, max]`
    /// (boundaries included). The box must not be inverted (`min <= max` on
    /// every axis, as [`BvhView`](crate::BvhView) proves of its nodes and as
    /// a triangle's bounds are); for an inverted one the answer is
    /// unspecified, though never a panic.
    #[inline]
    #[must_use]
    pub fn hits_box(&self, min: &[f32; 3], max: &[f32; 3]) -> bool {
        self.hits_bounds(&[min[0], min[1], min[2], 0.0], &[max[0], max[1], max[2], 0.0])
    }

    /// Whether the segment touches `node`'s box: [`PreparedRay::hits_box`]
    /// reading each corner straight from the node (its fourth word, the
    /// node's index or meta, lands in a lane no test reads).
    #[inline(always)]
    pub(crate) fn hits_node(&self, node: &Node) -> bool {
        let [min, max]: &[[f32; 4]; 2] = bytemuck::cast_ref(node);
        self.hits_bounds(min, max)
    }

    /// The slab test, in min/max form: per axis `t0 = (min − o)/d` and
    /// `t1 = (max − o)/d`, the near distance the smaller, the far the larger,
    /// clamped to `[tmin, tmax]`; then the extremes over the axes, widened
    /// against rounding, must overlap.
    ///
    /// For a finite `1/d` the smaller product is the one the sign of `d`
    /// picks (rounding is monotone and `min <= max`). For an axis the ray
    /// runs parallel to, `1/d = +inf`: a plane on the far side of the origin
    /// gives `±inf` and a plane through the origin `0·inf = NaN`. Every
    /// min/max below returns its *second* operand when either is NaN (the
    /// x86 `minps`/`maxps` rule, spelled out in the portable path), and the
    /// operands are ordered so that such an axis ends as the closed slab:
    /// no constraint when `min <= o <= max`, else `±inf`, which rejects.
    #[inline(always)]
    fn hits_bounds(&self, min: &[f32; 4], max: &[f32; 4]) -> bool {
        let (near, far) = self.slab_extremes(min, max);
        // Widening is monotone, so widening the extremes once is the same as
        // widening every lane (and widening tmin/tmax too only loosens the
        // test). An infinite extreme widens to NaN exactly when the box lies
        // outside a slab the ray runs parallel to (near = +inf, far = −inf),
        // and NaN fails the comparison: rejected, as it must be.
        if self.tmin >= 0.0 {
            // Both extremes are then non-negative wherever the test can pass
            // (a negative far rejects in either form).
            near * NEAR_SCALE <= far * FAR_SCALE
        } else {
            near - near.abs() * WIDEN <= far + far.abs() * WIDEN
        }
    }

    /// The near and far extremes of [`PreparedRay::hits_bounds`], SSE2
    /// (baseline on x86-64): four lanes per operation, the fourth ignored.
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2", not(srdh_portable_slab)))]
    #[inline(always)]
    fn slab_extremes(&self, min: &[f32; 4], max: &[f32; 4]) -> (f32, f32) {
        use core::arch::x86_64::{
            _mm_cvtss_f32, _mm_load_ps, _mm_loadu_ps, _mm_max_ps, _mm_max_ss, _mm_min_ps, _mm_min_ss,
            _mm_movehl_ps, _mm_mul_ps, _mm_set1_ps, _mm_shuffle_ps, _mm_sub_ps,
        };
        // SAFETY: each pointer is to four `f32`s (unaligned loads for the
        // corners, aligned ones for the `Lanes`), and SSE2 is enabled (the
        // `cfg`).
        unsafe {
            let origin = _mm_load_ps(self.origin.0.as_ptr());
            let inv = _mm_load_ps(self.inv_dir.0.as_ptr());
            let t0 = _mm_mul_ps(_mm_sub_ps(_mm_loadu_ps(min.as_ptr()), origin), inv);
            let t1 = _mm_mul_ps(_mm_sub_ps(_mm_loadu_ps(max.as_ptr()), origin), inv);
            // `_mm_min_ps(a, b)` is `a < b ? a : b`, `_mm_max_ps(a, b)` is
            // `a > b ? a : b`: a NaN in either gives `b`.
            let near = _mm_max_ps(_mm_min_ps(t1, t0), _mm_set1_ps(self.tmin));
            let far = _mm_min_ps(_mm_max_ps(t0, t1), _mm_set1_ps(self.tmax));
            // No NaN is left; reduce lanes x, y, z.
            let near = _mm_max_ss(
                _mm_max_ss(near, _mm_shuffle_ps::<0b01>(near, near)),
                _mm_movehl_ps(near, near),
            );
            let far = _mm_min_ss(
                _mm_min_ss(far, _mm_shuffle_ps::<0b01>(far, far)),
                _mm_movehl_ps(far, far),
            );
            (_mm_cvtss_f32(near), _mm_cvtss_f32(far))
        }
    }

    /// The near and far extremes of [`PreparedRay::hits_bounds`] on targets
    /// without SSE2. CI runs the core's tests on this path too
    /// (`--cfg srdh_portable_slab`).
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse2", not(srdh_portable_slab))))]
    #[inline(always)]
    fn slab_extremes(&self, min: &[f32; 4], max: &[f32; 4]) -> (f32, f32) {
        slab_extremes_portable(&self.origin.0, &self.inv_dir.0, min, max, self.tmin, self.tmax)
    }
}

/// The slab extremes with glam's vectors (NEON, wasm SIMD or scalar, as
/// the target has): the portable path, and the reference the SSE2 path is
/// tested against. `select(a < b, a, b)` is x86's `minps(a, b)` and
/// `select(a > b, a, b)` its `maxps(a, b)`, NaN rule included.
#[cfg_attr(
    all(target_arch = "x86_64", target_feature = "sse2", not(srdh_portable_slab)),
    allow(dead_code)
)]
#[inline(always)]
fn slab_extremes_portable(
    origin: &[f32; 4],
    inv: &[f32; 4],
    min: &[f32; 4],
    max: &[f32; 4],
    tmin: f32,
    tmax: f32,
) -> (f32, f32) {
    let three = |&[x, y, z, _]: &[f32; 4]| Vec3A::new(x, y, z);
    let (origin, inv) = (three(origin), three(inv));
    let t0 = (three(min) - origin) * inv;
    let t1 = (three(max) - origin) * inv;
    let near = Vec3A::select(t1.cmplt(t0), t1, t0);
    let far = Vec3A::select(t0.cmpgt(t1), t0, t1);
    let (tmin, tmax) = (Vec3A::splat(tmin), Vec3A::splat(tmax));
    let near = Vec3A::select(near.cmpgt(tmin), near, tmin).max_element();
    let far = Vec3A::select(far.cmplt(tmax), far, tmax).min_element();
    (near, far)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f32; 3], d: [f32; 3]) -> PreparedRay {
        PreparedRay::new(&Ray::new(o, d, 0.0, f32::INFINITY))
    }

    /// The box test's fourth lane, a node's index or meta word read as an
    /// `f32`, never makes a subnormal (a slow path on x86 cores) for any
    /// word that is a subnormal or small normal float.
    #[test]
    fn the_unread_lane_computes_no_subnormal() {
        let r = ray([0.5, -2.0, 3.0], [1.0, 0.0, -1e-30]);
        let (origin, inv) = (r.origin.0[3], r.inv_dir.0[3]);
        for word in [
            0u32,
            1,
            15,
            12_345,
            (1 << 23) - 1,
            1 << 23,
            1 << 24,
            0x0100_0000 | 0b1011,
        ] {
            let lane = f32::from_bits(word);
            let difference = lane - origin;
            assert!(difference.is_normal(), "word {word}: {difference:e}");
            assert!((difference * inv).is_normal(), "word {word}");
        }
    }

    /// Each of the six ray frames (dominant axis, either sign) finds a hit
    /// in front of it at the right distance and misses beside it.
    #[test]
    fn every_ray_frame_hits_and_misses_as_it_should() {
        let mut frames = [Frame::Xyz; 6];
        let mut made = 0;
        for axis in 0..3 {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            for sign in [1.0f32, -1.0] {
                let mut dir = [0.0; 3];
                (dir[axis], dir[u], dir[v]) = (sign, 0.25, -0.125);
                let corner = |du: f32, dv: f32| {
                    let mut p = [0.0; 3];
                    (p[axis], p[u], p[v]) = (2.0 * sign, 0.5 + du, -0.25 + dv);
                    p
                };
                let tri = Triangle::new(corner(1.0, 0.0), corner(0.0, 1.0), corner(-1.0, -1.0));
                let hit = ray([0.0; 3], dir);
                frames[made] = hit.shear.frame;
                made += 1;
                assert_eq!(tri.intersect(&hit), Some(2.0), "axis {axis}, sign {sign}");
                let mut beside = [0.0; 3];
                beside[u] = 1.5;
                assert_eq!(tri.intersect(&ray(beside, dir)), None, "axis {axis}, sign {sign}");
            }
        }
        for (i, frame) in frames.iter().enumerate() {
            assert!(!frames[..i].contains(frame), "{frames:?}");
        }
    }

    #[test]
    fn triangle_hit_reports_parameter_and_includes_edges() {
        let tri = Triangle::new([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]);
        assert_eq!(tri.intersect(&ray([0.25, 0.25, 0.0], [0.0, 0.0, 2.0])), Some(0.5));
        // On the edge from v0 to v1, on a vertex, and just outside.
        assert!(tri.intersect(&ray([0.5, 0.0, 0.0], [0.0, 0.0, 1.0])).is_some());
        assert!(tri.intersect(&ray([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])).is_some());
        assert!(tri.intersect(&ray([0.5, -1e-6, 0.0], [0.0, 0.0, 1.0])).is_none());
        // Both facings hit.
        assert!(tri.intersect(&ray([0.25, 0.25, 2.0], [0.0, 0.0, -1.0])).is_some());
    }

    #[test]
    fn triangle_range_is_inclusive_at_both_ends() {
        let tri = Triangle::new([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]);
        let at = |tmin, tmax| {
            tri.intersect(&PreparedRay::new(&Ray::new(
                [0.25, 0.25, 0.0],
                [0.0, 0.0, 1.0],
                tmin,
                tmax,
            )))
        };
        assert!(at(1.0, 1.0).is_some());
        assert!(at(0.0, 1.0).is_some());
        assert!(at(1.0, 2.0).is_some());
        assert!(at(1.0000001, 2.0).is_none());
        assert!(at(0.0, 0.9999999).is_none());
    }

    #[test]
    fn box_test_handles_axis_parallel_rays_on_a_slab_plane() {
        // Origin on the x = 0 plane of the box, moving along +z only.
        let r = ray([0.0, 0.5, -1.0], [0.0, 0.0, 1.0]);
        assert!(r.hits_box(&[0.0, 0.0, 0.0], &[1.0, 1.0, 1.0]));
        let r = ray([-0.001, 0.5, -1.0], [0.0, 0.0, 1.0]);
        assert!(!r.hits_box(&[0.0, 0.0, 0.0], &[1.0, 1.0, 1.0]));
        // -0.0 direction components behave like +0.0.
        let r = ray([1.0, 0.5, -1.0], [-0.0, 0.0, 1.0]);
        assert!(r.hits_box(&[0.0, 0.0, 0.0], &[1.0, 1.0, 1.0]));
        // A flat box (a triangle in a plane) is hit.
        let r = ray([0.5, 0.5, -1.0], [0.0, 0.0, 1.0]);
        assert!(r.hits_box(&[0.0, 0.0, 0.0], &[1.0, 1.0, 0.0]));
    }

    /// The segment's overlap with the box in f64, a zero direction being the
    /// closed slab: `(near, far)`, overlapping when `near <= far`.
    fn overlap_f64(r: &Ray, min: [f32; 3], max: [f32; 3]) -> (f64, f64) {
        let (mut near, mut far) = (f64::from(r.tmin), f64::from(r.tmax));
        for a in 0..3 {
            let (o, d) = (f64::from(r.origin[a]), f64::from(r.dir[a]));
            let (lo, hi) = (f64::from(min[a]), f64::from(max[a]));
            if d == 0.0 {
                if o < lo || o > hi {
                    return (f64::INFINITY, f64::NEG_INFINITY);
                }
                continue;
            }
            let (t0, t1) = ((lo - o) / d, (hi - o) / d);
            near = near.max(t0.min(t1));
            far = far.min(t0.max(t1));
        }
        (near, far)
    }

    /// Per axis: directions of both zeros, subnormal, unit and other sizes
    /// of both signs; origins below, on, inside and above the slab `[0, 1]`.
    /// Every combination over three axes, for three parameter ranges.
    fn box_test_cases(mut check: impl FnMut(&Ray, [f32; 3], [f32; 3])) {
        let dirs = [0.0, -0.0, 1e-40, -1e-40, 1.0, -1.0, 0.37, -3.5];
        let origins = [-1.0, 0.0, 0.5, 1.0, 2.0];
        let mut axis = [(0.0, 0.0); 40];
        for (i, slot) in axis.iter_mut().enumerate() {
            *slot = (origins[i % 5], dirs[i / 5]);
        }
        for (tmin, tmax) in [(0.0, 1.0), (0.0, f32::INFINITY), (-2.0, 0.75)] {
            for &(ox, dx) in &axis {
                for &(oy, dy) in &axis {
                    for &(oz, dz) in &axis {
                        let r = Ray::new([ox, oy, oz], [dx, dy, dz], tmin, tmax);
                        if r.is_traceable() {
                            check(&r, [0.0; 3], [1.0; 3]);
                            // A flat box, as a triangle in an axis plane has.
                            check(&r, [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn box_test_is_conservative_and_tight_against_f64() {
        let mut cases = 0;
        box_test_cases(|r, min, max| {
            let (near, far) = overlap_f64(r, min, max);
            // Parameters beyond f32's range are out of the test's reach (a
            // subnormal direction's `1/d` is `inf` in f32): skip those.
            if near.abs() > 1e30 && near.is_finite() || far.abs() > 1e30 && far.is_finite() {
                return;
            }
            let hit = PreparedRay::new(r).hits_box(&min, &max);
            if near <= far {
                assert!(hit, "missed a box the segment meets: {r:?} {min:?}–{max:?}");
            } else if near > far + 1e-5 * (1.0 + far.abs()) && !r.dir.iter().any(|d| d.is_subnormal()) {
                // (A subnormal component moves the ray by less than any f32
                // coordinate step over these ranges: the test may take it as
                // zero, which is tight in space if not in `t`.)
                assert!(!hit, "hit a box the segment misses: {r:?} {min:?}–{max:?}");
            }
            cases += 1;
        });
        assert!(cases > 100_000, "{cases}");
    }

    #[cfg(all(target_arch = "x86_64", target_feature = "sse2", not(srdh_portable_slab)))]
    #[test]
    fn sse2_slab_extremes_equal_the_portable_ones() {
        box_test_cases(|r, min, max| {
            let p = PreparedRay::new(r);
            let (min, max) = (
                Lanes([min[0], min[1], min[2], 0.0]),
                Lanes([max[0], max[1], max[2], 0.0]),
            );
            let simd = p.slab_extremes(&min.0, &max.0);
            let portable = slab_extremes_portable(&p.origin.0, &p.inv_dir.0, &min.0, &max.0, p.tmin, p.tmax);
            assert_eq!(simd, portable, "{r:?}");
        });
    }

    #[test]
    fn tabled_child_order_is_each_kernels_order() {
        let axes = [crate::Axis::X, crate::Axis::Y, crate::Axis::Z];
        for signs in 0..8u32 {
            let sign = |a: u32| if signs >> a & 1 != 0 { -1.0 } else { 1.0 };
            let r = PreparedRay::new(&Ray::new(
                [0.0; 3],
                [sign(0) * 0.5, sign(1) * 2.0, sign(2)],
                0.0,
                1.0,
            ));
            for axis in axes {
                for kernel in Kernel::ALL {
                    let node = Node::inner([0.0; 3], [1.0; 3], 1, axis, kernel);
                    let negative = signs >> axis.index() & 1 != 0;
                    assert_eq!(
                        r.right_first(node.meta) != 0,
                        kernel.right_first(negative),
                        "{kernel:?} on {axis:?}, signs {signs:03b}"
                    );
                }
            }
        }
    }

    #[test]
    fn degenerate_rays_are_not_traceable() {
        let ok = Ray::new([0.0; 3], [1.0, 0.0, 0.0], 0.0, 1.0);
        assert!(ok.is_traceable());
        for bad in [
            Ray { dir: [0.0; 3], ..ok },
            Ray {
                dir: [f32::NAN, 0.0, 1.0],
                ..ok
            },
            Ray {
                dir: [f32::INFINITY, 0.0, 1.0],
                ..ok
            },
            Ray {
                origin: [f32::NEG_INFINITY, 0.0, 0.0],
                ..ok
            },
            Ray { tmin: f32::NAN, ..ok },
            Ray { tmax: f32::NAN, ..ok },
            Ray { tmin: 2.0, ..ok },
        ] {
            assert!(!bad.is_traceable(), "{bad:?}");
        }
        assert!(Ray {
            tmax: f32::INFINITY,
            ..ok
        }
        .is_traceable());
    }
}

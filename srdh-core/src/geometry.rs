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

    /// [`Ray::new`] from glam vectors.
    #[inline]
    #[must_use]
    pub const fn from_vec3(origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> Ray {
        Ray::new(origin.to_array(), dir.to_array(), tmin, tmax)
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

impl From<[Vec3; 3]> for Triangle {
    #[inline]
    fn from([v0, v1, v2]: [Vec3; 3]) -> Triangle {
        Triangle::from_vec3(v0, v1, v2)
    }
}

impl From<Triangle> for [Vec3; 3] {
    #[inline]
    fn from(triangle: Triangle) -> [Vec3; 3] {
        triangle.vertices()
    }
}

impl Triangle {
    /// A triangle from its three vertices.
    #[inline]
    #[must_use]
    pub const fn new(v0: [f32; 3], v1: [f32; 3], v2: [f32; 3]) -> Triangle {
        Triangle { v: [v0, v1, v2] }
    }

    /// [`Triangle::new`] from glam vectors.
    #[inline]
    #[must_use]
    pub const fn from_vec3(v0: Vec3, v1: Vec3, v2: Vec3) -> Triangle {
        Triangle::new(v0.to_array(), v1.to_array(), v2.to_array())
    }

    /// The vertices as glam vectors.
    #[inline]
    #[must_use]
    pub fn vertices(&self) -> [Vec3; 3] {
        self.v.map(Vec3::from_array)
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

    /// Twice the triangle's area, `|(v1 − v0) × (v2 − v0)|`: the tie-break
    /// of a leaf's triangle order (the larger first), one formula for the
    /// builder and the run-time refit so that both order a leaf alike. The
    /// square root is glam's (libm's `sqrtf`), correctly rounded as
    /// `f32::sqrt` is; an overflowed cross product's NaN is returned as it
    /// is, as the CPU's square root returns it (libm's may flip its sign,
    /// which the leaf order, by `total_cmp`, would see).
    #[inline]
    #[must_use]
    pub fn doubled_area(&self) -> f32 {
        let [a, b, c] = self.v.map(Vec3::from_array);
        let cross = (b - a).cross(c - a);
        let squared = cross.length_squared();
        if squared.is_nan() {
            squared
        } else {
            // The square root of `squared`: `length` takes the same sum.
            cross.length()
        }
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

    /// [`Triangle::intersect`] with the hit's barycentric coordinates: the
    /// same hits, the same `t`, and the `u`, `v` of the edge functions that
    /// test decided with (see [`TriangleHit`]), computed again for the hit
    /// only, so that the test itself stays as it is.
    #[inline]
    #[must_use]
    pub fn intersect_hit(&self, ray: &PreparedRay) -> Option<TriangleHit> {
        let t = self.intersect(ray)?;
        Some(TriangleHit::from_edges(t, self.edge_functions(ray)))
    }

    /// The edge functions of [`Triangle::intersect`] for `ray`, the weights
    /// of vertices 0, 1 and 2: its single-precision arithmetic, step for
    /// step, and where that gives a zero or a non-finite value, its
    /// double-precision values (`edge_functions_wide`), as the test
    /// decides.
    fn edge_functions(&self, ray: &PreparedRay) -> [f64; 3] {
        let s = &ray.shear;
        let o = ray.origin();
        let [a, b, c] = s.frame.permute(self.v.map(|p| Vec3A::from_array(p) - o));
        let shear = |v: Vec3A| v - s.scale * Vec3A::splat(v.z);
        let (a, b, c) = (shear(a), shear(b), shear(c));
        let edges = [
            c.x * b.y - c.y * b.x,
            a.x * c.y - a.y * c.x,
            b.x * a.y - b.y * a.x,
        ];
        if edges.iter().all(|e| e.is_finite() && *e != 0.0) {
            edges.map(f64::from)
        } else {
            edge_functions_wide(s, o, &self.v, [a, b, c])
        }
    }
}

/// What [`Triangle::intersect_hit`] found: the hit parameter and the hit's
/// barycentric coordinates.
///
/// The hit point is `(1 − u − v)·v[0] + u·v[1] + v·v[2]` (the triangle's
/// vertices as stored; Embree's and OptiX's convention), with `u` and `v`
/// in `[0, 1]` and `u + v <= 1` up to rounding; it is also
/// `origin + t·dir`, within the rounding of each computation. The
/// coordinates are the edge functions that decided the hit, normalised:
/// like `t`, they come with the hit, never decide it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    /// The hit parameter: the point `origin + t·dir`, `tmin <= t <= tmax`.
    pub t: f32,
    /// The weight of vertex 1.
    pub u: f32,
    /// The weight of vertex 2.
    pub v: f32,
}

impl TriangleHit {
    /// From the three edge functions of a hit (the weights of vertices 0, 1
    /// and 2, of one sign and not all zero, so their sum is not zero),
    /// normalised in double, where the sum of finite `f32` products cannot
    /// overflow.
    #[inline(always)]
    fn from_edges(t: f32, [e0, e1, e2]: [f64; 3]) -> TriangleHit {
        let sum = e0 + e1 + e2;
        TriangleHit {
            t,
            u: (e1 / sum) as f32,
            v: (e2 / sum) as f32,
        }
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
/// whose single-precision edge functions overflowed: the signs of
/// [`edge_functions_wide`].
#[cold]
#[inline(never)]
fn edge_signs_wide(s: &Shear, origin: Vec3A, vertices: &[[f32; 3]; 3], sheared: [Vec3A; 3]) -> bool {
    let [u, v, w] = edge_functions_wide(s, origin, vertices, sheared);
    edge_signs_agree(u, v, w)
}

/// The edge functions in double. A vertex whose sheared `f32` coordinates
/// `sheared` are finite keeps them, so a triangle that shares its edge and
/// stays in single precision decides that edge alike (products of `f32`
/// values are exact in `f64`); a vertex whose `f32` coordinates overflowed
/// is sheared again in double from its original coordinates, where nothing
/// overflows (|x| ≤ 2·f32::MAX, products below 2³⁰⁰). The edge functions
/// are then finite, and their signs watertight as in single precision,
/// since each vertex is mapped the same way in every triangle.
#[inline]
fn edge_functions_wide(s: &Shear, origin: Vec3A, vertices: &[[f32; 3]; 3], sheared: [Vec3A; 3]) -> [f64; 3] {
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
    [cx * by - cy * bx, ax * cy - ay * cx, bx * ay - by * ax]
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
/// time so that a ray's table is one load, not twelve kernel evaluations
/// (docs/decisions.md, *Compile-time order tables and frame swizzles*).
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
/// = −1`, never subnormal (docs/decisions.md, *No subnormal lanes*).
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

    /// Lower `tmax` to `t`, never raising it: the segment a closest-hit
    /// traversal shrinks ([`Step::Shrink`](crate::visit::Step::Shrink)).
    #[inline(always)]
    pub(crate) fn shrink_tmax(&mut self, t: f32) {
        self.tmax = self.tmax.min(t);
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
mod tests;

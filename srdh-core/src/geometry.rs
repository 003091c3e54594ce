//! Rays, triangles, and the two intersection tests traversal is made of.

use crate::Node;
use bytemuck::{Pod, Zeroable};
use glam::{BVec3A, Vec3, Vec3A, Vec4};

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
        let o = ray.origin;
        let a = Vec3A::from_array(self.v[0]) - o;
        let b = Vec3A::from_array(self.v[1]) - o;
        let c = Vec3A::from_array(self.v[2]) - o;
        let (kx, ky, kz) = (s.kx, s.ky, s.kz);
        // Shear and scale the vertices into the ray's coordinate frame.
        let ax = a[kx] - s.sx * a[kz];
        let ay = a[ky] - s.sy * a[kz];
        let bx = b[kx] - s.sx * b[kz];
        let by = b[ky] - s.sy * b[kz];
        let cx = c[kx] - s.sx * c[kz];
        let cy = c[ky] - s.sy * c[kz];
        let (u, v, w) = (cx * by - cy * bx, ax * cy - ay * cx, bx * ay - by * ax);
        // Rounding is monotonic, so each edge function has its exact sign or
        // is zero. On an edge in single precision, redo the edge functions in
        // double, where these products are exact, so that the two triangles
        // sharing the edge decide consistently (and a tiny value does not
        // round to zero and lose its sign).
        let inside = if u == 0.0 || v == 0.0 || w == 0.0 {
            let (ax, ay, bx, by, cx, cy) = (
                f64::from(ax),
                f64::from(ay),
                f64::from(bx),
                f64::from(by),
                f64::from(cx),
                f64::from(cy),
            );
            edge_signs_agree(cx * by - cy * bx, ax * cy - ay * cx, bx * ay - by * ax)
        } else {
            edge_signs_agree(u, v, w)
        };
        if !inside {
            return None;
        }
        // The edge tests decided *whether* the line meets the triangle; the
        // hit parameter comes from the plane equation in double precision,
        // where the vertex-minus-origin differences are exact. So a hit at
        // exactly `tmin` or `tmax` (an origin on the triangle's plane, say) is
        // decided as an exact evaluation decides it, not by the rounding of
        // the sheared frame. Only triangles that pass the edge tests get here.
        let wide = |p: [f32; 3]| Vec3::from_array(p).as_dvec3();
        let origin = ray.origin.as_dvec3();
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
/// zero means a degenerate triangle or a ray in its plane: no hit.
#[inline]
fn edge_signs_agree<T: PartialOrd + Default>(u: T, v: T, w: T) -> bool {
    let zero = T::default();
    let any_negative = u < zero || v < zero || w < zero;
    let any_positive = u > zero || v > zero || w > zero;
    !(any_negative && any_positive) && (any_negative || any_positive)
}

/// The per-ray constants of the watertight triangle test.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Shear {
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
}

/// `2·γ(3)` with `γ(n) = n·ε / (1 − n·ε)`, `ε = 2⁻²⁴`: widening the far
/// slab distance by this relative amount makes the box test conservative
/// against rounding (Ize, "Robust BVH Ray Traversal", JCGT 2013). The near
/// distance is lowered by the same amount, because it is also compared with
/// `tmax`, against the triangle test's own rounded `t`: a hit at `t = tmax`
/// on a box face must not be culled. So a box never rejects a ray that hits a
/// triangle inside it.
const WIDEN: f32 = 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// A ray with everything the box and triangle tests need precomputed once.
#[derive(Clone, Copy, Debug)]
pub struct PreparedRay {
    origin: Vec3A,
    dir: Vec3A,
    inv_dir: Vec3A,
    /// Lanes whose direction has its sign bit set (for the near/far planes).
    negative: BVec3A,
    /// Same as `negative`, bit `a` for axis `a`, for the kernels.
    negative_bits: u32,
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
        let origin = Vec3A::from_array(ray.origin);
        let dir = Vec3A::from_array(ray.dir);
        let negative_bits = (ray.dir[0].is_sign_negative() as u32)
            | (ray.dir[1].is_sign_negative() as u32) << 1
            | (ray.dir[2].is_sign_negative() as u32) << 2;
        let negative = BVec3A::new(
            negative_bits & 1 != 0,
            negative_bits & 2 != 0,
            negative_bits & 4 != 0,
        );
        // The dominant axis becomes z; swapping x and y for a negative z keeps
        // the winding, so the sign tests above accept both orientations alike.
        let kz = dir.abs().max_position();
        let mut kx = if kz == 2 { 0 } else { kz + 1 };
        let mut ky = if kx == 2 { 0 } else { kx + 1 };
        if dir[kz] < 0.0 {
            core::mem::swap(&mut kx, &mut ky);
        }
        let sz = 1.0 / dir[kz];
        let shear = Shear {
            kx,
            ky,
            kz,
            sx: dir[kx] * sz,
            sy: dir[ky] * sz,
        };
        PreparedRay {
            origin,
            dir,
            inv_dir: dir.recip(),
            negative,
            negative_bits,
            tmin: ray.tmin,
            tmax: ray.tmax,
            shear,
            traceable,
        }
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

    /// Whether the segment `[tmin, tmax]` touches the box `[min, max]`
    /// (boundaries included).
    #[inline]
    #[must_use]
    pub fn hits_box(&self, min: &[f32; 3], max: &[f32; 3]) -> bool {
        self.hits_bounds(Vec3A::from_array(*min), Vec3A::from_array(*max))
    }

    /// Whether the segment touches `node`'s box: [`PreparedRay::hits_box`]
    /// with each corner fetched by one 16-byte load (the fourth lane, the
    /// node's index or meta word, is ignored by every operation below).
    #[inline(always)]
    pub(crate) fn hits_node(&self, node: &Node) -> bool {
        let words: &[f32; 8] = bytemuck::cast_ref(node);
        let min = Vec3A::from_vec4(Vec4::from_slice(&words[..4]));
        let max = Vec3A::from_vec4(Vec4::from_slice(&words[4..]));
        self.hits_bounds(min, max)
    }

    /// The slab test. Near and far planes are chosen by the direction's sign,
    /// so a zero direction component gives `±inf` or, for an origin exactly
    /// on a plane, `0·inf = NaN`; the selects ignore a NaN lane, which is
    /// right: such a ray runs inside the closed slab for every `t`.
    #[inline(always)]
    fn hits_bounds(&self, min: Vec3A, max: Vec3A) -> bool {
        let near_plane = Vec3A::select(self.negative, max, min);
        let far_plane = Vec3A::select(self.negative, min, max);
        let near = (near_plane - self.origin) * self.inv_dir;
        let far = (far_plane - self.origin) * self.inv_dir;
        let tmin = Vec3A::splat(self.tmin);
        let tmax = Vec3A::splat(self.tmax);
        // `cmpgt`/`cmplt` are false for NaN, so a NaN lane falls back to tmin/tmax.
        let near = Vec3A::select(near.cmpgt(tmin), near, tmin).max_element();
        let far = Vec3A::select(far.cmplt(tmax), far, tmax).min_element();
        // Widening is monotone, so widening the extremes once is the same as
        // widening every lane (and widening tmin/tmax too only loosens the
        // test). An infinite extreme widens to NaN exactly when the box lies
        // outside a slab the ray runs parallel to (near = +inf, far = −inf),
        // and NaN fails the comparison: rejected, as it must be.
        near - near.abs() * WIDEN <= far + far.abs() * WIDEN
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f32; 3], d: [f32; 3]) -> PreparedRay {
        PreparedRay::new(&Ray::new(o, d, 0.0, f32::INFINITY))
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

//! The `bake` target: arbitrary soups on an integer grid through every
//! build, and every tree checked against brute force.

use crate::check::{check_ray, check_rays};
use crate::input::{pick, Reader};
use srdh_build::allhits::AllHits;
use srdh_build::bake::{self, BakeConfig, Method};
use srdh_build::blob::encode_blob;
use srdh_build::error::BuildError;
use srdh_build::sah::{build_sah, SahConfig, MAX_BINS};
use srdh_build::scene::{Camera, Light, Scene};
use srdh_build::srdh::{
    build_srdh, CostModel, Fallback, KernelAxes, KernelSet, LeafRule, LookAhead, SrdhConfig, TopKernels,
    TwoLevelTops,
};
use srdh_build::tree::Bvh;
use srdh_core::{BvhView, Kernel, PreparedRay, Ray, Triangle, MAX_DEPTH, MAX_LEAF_TRIANGLES};

// Parameter tables, indexed by a byte modulo their length. The last entries
// of each are out of range, so invalid configurations are fuzzed too.
const BINS: [usize; 14] = [2, 3, 4, 5, 7, 8, 16, 32, 64, 255, MAX_BINS, 0, 1, MAX_BINS + 1];
const LEAF_SIZES: [u32; 10] = [
    1,
    2,
    3,
    4,
    8,
    16,
    64,
    MAX_LEAF_TRIANGLES,
    0,
    MAX_LEAF_TRIANGLES + 1,
];
const DEPTHS: [usize; 12] = [
    MAX_DEPTH,
    1,
    2,
    3,
    4,
    5,
    6,
    8,
    16,
    MAX_DEPTH - 1,
    0,
    MAX_DEPTH + 1,
];
const COSTS: [f32; 11] = [
    1.0,
    0.0,
    0.5,
    2.0,
    1e-30,
    1e30,
    f32::MAX,
    f32::MIN_POSITIVE,
    -1.0,
    f32::NAN,
    f32::INFINITY,
];
const WEIGHTS: [f64; 9] = [
    1.0,
    0.0,
    0.25,
    4.0,
    1e300,
    f64::MAX,
    -1.0,
    f64::NAN,
    f64::INFINITY,
];
/// Powers of two, so the grid stays exact.
const SCALES: [f32; 8] = [
    1.0,
    0.25,
    1.0 / 1024.0,
    1024.0,
    1.0 / (1u64 << 60) as f32,
    (1u64 << 60) as f32,
    f32::MIN_POSITIVE,
    f32::from_bits((127 + 100) << 23),
];
/// Axis-parallel direction lengths.
const LENGTHS: [f32; 6] = [1.0, 2.0, 0.5, 1e-30, 1e30, 127.0];
const T_VALUES: [f32; 16] = [
    0.0,
    1.0,
    f32::INFINITY,
    f32::NEG_INFINITY,
    0.5,
    1e-4,
    1.0 - 1e-4,
    2.0,
    10.0,
    1000.0,
    -1.0,
    f32::NAN,
    0.25,
    3.0,
    f32::MAX,
    -0.0,
];
const MAX_TRIANGLES: u8 = 64;
const MAX_RAYS: usize = 64;

/// Flag bits of [`BakeCase::flags`].
pub mod flags {
    /// Bits 0–1: the SAH build's kernel ([`srdh_core::Kernel::from_bits`]).
    pub const KERNEL: u8 = 0b11;
    /// The SRDH build prices children with [`srdh_build::srdh::CostModel::Literal`].
    pub const LITERAL: u8 = 1 << 2;
    /// Also run the whole [`srdh_build::bake::bake`] (training render included).
    pub const FULL_BAKE: u8 = 1 << 3;
    /// Bits 4–5: kernel passes of `ordered` and `srdh_stage`.
    pub const PASSES_SHIFT: u8 = 4;
    /// Coordinates are `i16` (two bytes each), not `i8`.
    pub const WIDE: u8 = 1 << 6;
    /// The SRDH build's leaf rule is [`srdh_build::srdh::LeafRule::Rays`]
    /// (otherwise `Sah`).
    pub const RAY_LEAVES: u8 = 1 << 7;
}

/// One `bake` input, decoded: parameter indices into the tables above,
/// triangles on the grid, rays.
///
/// Byte layout: `bins leaf depth traversal_cost triangle_cost sah_weight
/// flags scale train look n`, then `n % 65` triangles of nine coordinates
/// (`i8`, or little-endian `i16` with [`flags::WIDE`]), then rays ([`RayCase`])
/// until the input ends (at most 64). Coordinates are multiplied by the
/// scale (bits 0–2 of `scale`; bits 3–4, modulo 3, pick the SRDH build's
/// kernel axes: split, any, both; bits 5–6 its two-level estimate's levels,
/// bit 7 the tops it shapes: those below exponent 1, or every top both ways);
/// the first `(train & 0x7f) % (rays + 1)` rays train the SRDH build, and
/// bit 7 of `train` has it shaped with both kernel sets
/// ([`srdh_build::srdh::TopKernels::Both`]); bit 7 of `sah_weight` (which
/// picks the weight modulo its table) turns the stage's fallback to the SAH
/// tree off ([`srdh_build::srdh::Fallback::None`]). `look` sets the
/// SRDH build's look-ahead: bits 0–2 its candidates minus one, bits 3–7 its
/// least share of the rays, in 31ths (its largest node is the default, 64).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BakeCase {
    pub bins: u8,
    pub leaf: u8,
    pub depth: u8,
    pub traversal_cost: u8,
    pub triangle_cost: u8,
    pub sah_weight: u8,
    pub flags: u8,
    pub scale: u8,
    pub train: u8,
    pub look: u8,
    pub triangles: Vec<[i16; 9]>,
    pub rays: Vec<RayCase>,
}

/// One ray of a [`BakeCase`]: `origin` on the grid (plus half a step on
/// each axis whose `half` bit is set); `dir_mode < 0x80` is axis-parallel
/// (axis `mode % 3`, negative with bit 2, length `LENGTHS[(mode >> 3) % 6]`,
/// the zero components `-0.0` with bit 6), otherwise the integer vector
/// `dir` (which may be zero); `tmin` and `tmax` index a table of values
/// (0, 1, ±inf, NaN, 1e-4, …).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCase {
    pub origin: [i8; 3],
    pub half: u8,
    pub dir_mode: u8,
    pub dir: [i8; 3],
    pub tmin: u8,
    pub tmax: u8,
}

impl BakeCase {
    /// Decode an input (every input decodes).
    #[must_use]
    pub fn decode(data: &[u8]) -> BakeCase {
        let mut r = Reader::new(data);
        let mut case = BakeCase {
            bins: r.u8(),
            leaf: r.u8(),
            depth: r.u8(),
            traversal_cost: r.u8(),
            triangle_cost: r.u8(),
            sah_weight: r.u8(),
            flags: r.u8(),
            scale: r.u8(),
            train: r.u8(),
            look: r.u8(),
            ..BakeCase::default()
        };
        let n = r.u8() % (MAX_TRIANGLES + 1);
        let wide = case.flags & flags::WIDE != 0;
        for _ in 0..n {
            let mut t = [0i16; 9];
            for x in &mut t {
                *x = if wide { r.i16() } else { i16::from(r.i8()) };
            }
            case.triangles.push(t);
        }
        while !r.is_empty() && case.rays.len() < MAX_RAYS {
            let origin = [r.i8(), r.i8(), r.i8()];
            let half = r.u8();
            let dir_mode = r.u8();
            let dir = if dir_mode >= 0x80 {
                [r.i8(), r.i8(), r.i8()]
            } else {
                [0; 3]
            };
            case.rays.push(RayCase {
                origin,
                half,
                dir_mode,
                dir,
                tmin: r.u8(),
                tmax: r.u8(),
            });
        }
        case
    }

    /// The input that decodes to this case. Triangles must fit `i8` unless
    /// [`flags::WIDE`] is set, at most 64 triangles and 64 rays.
    #[must_use]
    pub fn encode(&self) -> Vec<u8> {
        let mut out = vec![
            self.bins,
            self.leaf,
            self.depth,
            self.traversal_cost,
            self.triangle_cost,
            self.sah_weight,
            self.flags,
            self.scale,
            self.train,
            self.look,
            self.triangles.len() as u8,
        ];
        for t in &self.triangles {
            for &x in t {
                if self.flags & flags::WIDE != 0 {
                    out.extend_from_slice(&x.to_le_bytes());
                } else {
                    out.push(x as i8 as u8);
                }
            }
        }
        for ray in &self.rays {
            out.extend(ray.origin.map(|x| x as u8));
            out.extend([ray.half, ray.dir_mode]);
            if ray.dir_mode >= 0x80 {
                out.extend(ray.dir.map(|x| x as u8));
            }
            out.extend([ray.tmin, ray.tmax]);
        }
        out
    }

    fn scale(&self) -> f32 {
        pick(&SCALES, self.scale)
    }

    /// The triangle soup.
    #[must_use]
    pub fn soup(&self) -> Vec<Triangle> {
        let s = self.scale();
        let p = |t: &[i16; 9], i: usize| [0, 1, 2].map(|a| f32::from(t[3 * i + a]) * s);
        self.triangles
            .iter()
            .map(|t| Triangle::new(p(t, 0), p(t, 1), p(t, 2)))
            .collect()
    }

    /// The rays.
    #[must_use]
    pub fn rays(&self) -> Vec<Ray> {
        self.rays.iter().map(|r| r.ray(self.scale())).collect()
    }

    fn sah_config(&self) -> SahConfig {
        SahConfig {
            bins: pick(&BINS, self.bins),
            traversal_cost: pick(&COSTS, self.traversal_cost),
            triangle_cost: pick(&COSTS, self.triangle_cost),
            max_leaf_size: pick(&LEAF_SIZES, self.leaf),
            max_depth: pick(&DEPTHS, self.depth),
            kernel: Kernel::from_bits(u32::from(self.flags & flags::KERNEL)),
        }
    }

    fn srdh_config(&self) -> SrdhConfig {
        SrdhConfig {
            sah: self.sah_config(),
            kernels: KernelSet::All,
            cost_model: if self.flags & flags::LITERAL != 0 {
                CostModel::Literal
            } else {
                CostModel::Gated
            },
            sah_weight: pick(&WEIGHTS, self.sah_weight),
            hit_exponents: SrdhConfig::default().hit_exponents,
            kernel_axes: [KernelAxes::Split, KernelAxes::Any, KernelAxes::Both]
                [usize::from(self.scale >> 3 & 0b11) % 3],
            two_level_levels: usize::from(self.scale >> 5 & 0b11),
            two_level_tops: if self.scale & 0x80 != 0 {
                TwoLevelTops::Both
            } else {
                TwoLevelTops::BelowOne
            },
            top_kernels: if self.train & 0x80 != 0 {
                TopKernels::Both
            } else {
                TopKernels::Same
            },
            look_ahead: LookAhead {
                candidates: 1 + usize::from(self.look & 0b111),
                min_ray_share: f64::from(self.look >> 3) / 31.0,
                ..LookAhead::DEFAULT
            },
            leaf_rule: if self.flags & flags::RAY_LEAVES != 0 {
                LeafRule::Rays
            } else {
                LeafRule::Sah
            },
            fallback: if self.sah_weight & 0x80 != 0 {
                Fallback::None
            } else {
                Fallback::Ordered
            },
        }
    }
}

impl RayCase {
    fn ray(&self, scale: f32) -> Ray {
        let origin = [0, 1, 2].map(|a| {
            let half = if self.half >> a & 1 != 0 { 0.5 } else { 0.0 };
            (f32::from(self.origin[a]) + half) * scale
        });
        let dir = if self.dir_mode < 0x80 {
            let zero = if self.dir_mode & 0x40 != 0 { -0.0 } else { 0.0 };
            let mut dir = [zero; 3];
            let length = pick(&LENGTHS, self.dir_mode >> 3);
            dir[usize::from(self.dir_mode % 3)] = if self.dir_mode & 4 != 0 { -length } else { length };
            dir
        } else {
            self.dir.map(f32::from)
        };
        Ray::new(
            origin,
            dir.map(|d| d * scale),
            pick(&T_VALUES, self.tmin),
            pick(&T_VALUES, self.tmax),
        )
    }
}

/// Whether the SAH parameters are in their documented ranges and `triangles`
/// fit: `max_depth` levels hold `max_leaf_size · 2^(max_depth − 1)`.
fn sah_valid(c: &SahConfig, triangles: usize) -> bool {
    (2..=MAX_BINS).contains(&c.bins)
        && (1..=MAX_LEAF_TRIANGLES).contains(&c.max_leaf_size)
        && (1..=MAX_DEPTH).contains(&c.max_depth)
        && [c.traversal_cost, c.triangle_cost]
            .iter()
            .all(|x| x.is_finite() && *x >= 0.0)
        && triangles as u128 <= u128::from(c.max_leaf_size) << (c.max_depth - 1)
}

/// A build result: a tree when the parameters are valid, an error otherwise.
fn expect_tree(what: &str, result: Result<Bvh, BuildError>, valid: bool) -> Option<Bvh> {
    match result {
        Ok(bvh) => {
            assert!(valid, "{what} accepted invalid parameters");
            Some(bvh)
        }
        Err(e) => {
            assert!(!valid, "{what} failed on a valid input: {e}");
            assert!(
                matches!(
                    e,
                    BuildError::InvalidConfig(_) | BuildError::DepthTooSmall { .. } | BuildError::Conflict(_)
                ),
                "{what}: unexpected error {e}"
            );
            None
        }
    }
}

/// Input: a [`BakeCase`]. The SAH build, the SRDH build (trained on the
/// first rays, all four kernels, given the SAH tree of the soup mirrored to
/// copy from), `bake::ordered`, `bake::srdh_stage` and,
/// with [`flags::FULL_BAKE`], the whole `bake::bake` and `bake::bake_with_rays`
/// (the same tree as `srdh_stage`) must succeed exactly when
/// the parameters are valid; every tree must be a permutation of the soup,
/// survive the blob writer and validator, and answer every ray exactly as
/// testing every triangle of the soup does; the all-hits trace must record
/// exactly the triangles each ray hits.
pub fn bake(data: &[u8]) {
    let case = BakeCase::decode(data);
    let soup = case.soup();
    let rays = case.rays();
    let srdh = case.srdh_config();
    let valid = sah_valid(&srdh.sah, soup.len());
    let Some(sah) = expect_tree("build_sah", build_sah(&soup, &srdh.sah), valid) else {
        return;
    };
    check_tree(&sah, &soup, &rays);

    let train = &rays[..usize::from(case.train & 0x7f) % (rays.len() + 1)];
    let hits = AllHits::trace(&sah, train);
    assert_eq!(hits.ray_count(), train.len());
    for (i, ray) in train.iter().enumerate() {
        let prepared = PreparedRay::new(ray);
        let expected: Vec<u32> = (0..soup.len() as u32)
            .filter(|&t| prepared.is_traceable() && soup[t as usize].intersect(&prepared).is_some())
            .collect();
        assert_eq!(hits.hits(i), &expected[..], "all-hits of {ray:?}");
    }

    let srdh_valid = valid && srdh.sah_weight.is_finite() && srdh.sah_weight >= 0.0 && srdh.check().is_ok();
    // `build_srdh` copies subtrees from the SAH tree it is given; given one
    // of other triangles (the soup mirrored), it must copy none that is
    // wrong, and `srdh_stage` below gets the soup's own.
    let mirror = |v: [f32; 3]| [-v[0], v[1], v[2]];
    let mirrored: Vec<Triangle> = soup
        .iter()
        .map(|t| Triangle::new(mirror(t.v[0]), mirror(t.v[1]), mirror(t.v[2])))
        .collect();
    let foreign = build_sah(&mirrored, &srdh.sah).unwrap_or_else(|_| sah.clone());
    if let Some(bvh) = expect_tree(
        "build_srdh",
        build_srdh(&soup, &foreign, train, &hits, &srdh),
        srdh_valid,
    ) {
        check_tree(&bvh, &soup, &rays);
    }
    let config = BakeConfig {
        method: Method::Srdh,
        train_res: 3,
        train_seed: 7,
        srdh,
        kernel_passes: usize::from(case.flags >> flags::PASSES_SHIFT & 0b11),
        wide_opening: srdh_build::wide::WideOpening::Rays,
        wide_order: srdh_build::wide::WideOrder::Kernels,
    };
    let mut ordered = bake::ordered(&sah, train, &hits, &config);
    check_tree(&ordered, &soup, &rays);
    // The same tree collapsed by the training rays' visits, then with its
    // wide orders chosen from them.
    ordered.collapse_by_visits(train);
    check_tree(&ordered, &soup, &rays);
    ordered.choose_wide_orders(train);
    check_tree(&ordered, &soup, &rays);
    let scene = Scene {
        triangles: soup.clone(),
        camera: camera(&rays),
        lights: rays
            .iter()
            .take(2)
            .map(|r| Light::Point {
                position: r.origin.map(f64::from),
            })
            .collect(),
    };
    let staged = expect_tree(
        "srdh_stage",
        bake::srdh_stage(&soup, &sah, train, &hits, &config).map(|(bvh, _)| bvh),
        srdh_valid,
    );
    if let Some(bvh) = &staged {
        check_tree(bvh, &soup, &rays);
    }
    if case.flags & flags::FULL_BAKE != 0 {
        for method in Method::ALL {
            let config = BakeConfig { method, ..config };
            // Every bake checks the whole configuration first.
            let valid = if method == Method::Sah {
                valid && srdh.check().is_ok()
            } else {
                srdh_valid
            };
            if let Some(bvh) = expect_tree("bake", bake::bake(&scene, &config), valid) {
                check_tree(&bvh, &soup, &rays);
            }
            // Trained on the given rays: the stages above, composed.
            if let Some(bvh) = expect_tree(
                "bake_with_rays",
                bake::bake_with_rays(&soup, train, &config),
                valid,
            ) {
                check_tree(&bvh, &soup, &rays);
                if let (Method::Srdh, Some(staged)) = (method, &staged) {
                    assert!(
                        bvh.nodes() == staged.nodes(),
                        "bake_with_rays is not srdh_stage's tree"
                    );
                }
            }
        }
    }
}

/// A camera from the last ray (degenerate ones are allowed: they make no rays).
fn camera(rays: &[Ray]) -> Camera {
    let ray = rays
        .last()
        .copied()
        .unwrap_or(Ray::new([0.0, 0.0, -100.0], [0.0, 0.0, 1.0], 0.0, 1.0));
    let eye = ray.origin.map(f64::from);
    Camera {
        eye,
        target: [0, 1, 2].map(|a| eye[a] + f64::from(ray.dir[a])),
        up: [0.0, 1.0, 0.0],
        fov_y_deg: 60.0,
    }
}

/// `bvh` holds a permutation of `soup`, its blob validates to the same
/// arrays, and it answers every ray as brute force over `soup` does.
fn check_tree(bvh: &Bvh, soup: &[Triangle], rays: &[Ray]) {
    let mut order = bvh.source_index().to_vec();
    assert_eq!(order.len(), soup.len());
    for (t, &i) in bvh.triangles().iter().zip(&order) {
        assert!(*t == soup[i as usize], "triangle {i} changed in the build");
    }
    order.sort_unstable();
    assert!(
        order.iter().enumerate().all(|(k, &i)| k == i as usize),
        "not a permutation"
    );
    let blob = encode_blob(bvh.view()).expect("a built tree encodes");
    let view = BvhView::from_bytes(&blob).expect("a built tree's blob validates");
    assert!(view.nodes() == bvh.nodes() && view.triangles() == bvh.triangles());
    assert!(
        view.wide_nodes() == bvh.wide_nodes(),
        "the blob keeps the wide tree"
    );
    assert_eq!(view.depth(), bvh.depth());
    check_rays(&view, soup, rays);
    for ray in crate::blob::fixed_rays() {
        check_ray(&view, soup, &ray);
    }
}

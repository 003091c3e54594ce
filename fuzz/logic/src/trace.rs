//! The `trace` target: arbitrary rays through valid blobs.

use crate::check::check_rays;
use crate::exact::{segment_meets_soup, Exact};
use crate::input::Reader;
use srdh_build::blob::{encode_blob, BlobBytes};
use srdh_build::sah::{build_sah, SahConfig};
use srdh_core::{BvhView, Kernel, Ray, Triangle};
use std::sync::OnceLock;

/// Values a ray field can name with one byte: the bit patterns that break
/// naive box and triangle tests.
const SPECIALS: [f32; 24] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    -0.5,
    1e-4,
    1.0 - 1e-4,
    f32::EPSILON,
    f32::MIN_POSITIVE,
    -f32::MIN_POSITIVE,
    f32::from_bits(1),           // smallest denormal
    f32::from_bits(0x8000_0001), // its negative
    f32::from_bits(0x007f_ffff), // largest denormal
    1e-30,
    1e38,
    -1e38,
    f32::MAX,
    f32::MIN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::NAN,
    f32::from_bits(0xffc0_0000), // negative quiet NaN
    f32::from_bits(0x7f80_0001), // signalling NaN
];
/// Tags below this are `SPECIALS`, tags from it up to `RAW` are multiples of
/// 1/4 around zero (`GRID_ZERO` is 0.0), `RAW` is followed by four bytes of
/// raw little-endian bits.
const GRID_FIRST: u8 = SPECIALS.len() as u8;
const GRID_ZERO: u8 = 140;
const RAW: u8 = 0xff;

/// Most rays one input decodes to.
const MAX_RAYS: usize = 256;

/// Input: rays, each eight fields in `Ray` order (origin, tmin, dir, tmax),
/// each field one tag byte: a special value (NaN, ±inf, denormals, ±0, 1e38,
/// …), a multiple of 1/4 in about ±29 (where the soup is), or [`RAW`] and
/// four bytes of arbitrary bits.
///
/// Every ray goes through three blobs baked once from a fixed soup (SAH trees
/// with leaves of one and eight triangles, one with all four kernels mixed):
/// `occluded` must equal brute force over the blob's triangles and exact
/// arithmetic (`crate::exact`) wherever that decides, the counted
/// and reference traversals must agree with it, and the visits must be
/// bounded by the tree's size.
pub fn trace(data: &[u8]) {
    let rays = decode_rays(data);
    for blob in blobs() {
        let view = BvhView::from_bytes(blob).expect("a baked blob validates");
        check_rays(&view, view.triangles(), &rays);
        for ray in &rays {
            let hit = srdh_core::occluded(&view, ray);
            let exact = segment_meets_soup(view.triangles(), ray);
            assert!(
                exact == Exact::Near || hit == (exact == Exact::Hit),
                "occluded is {hit}, exact arithmetic says {exact:?}, for {ray:?}"
            );
        }
    }
}

/// The rays an input of [`trace`] names.
pub(crate) fn decode_rays(data: &[u8]) -> Vec<Ray> {
    let mut r = Reader::new(data);
    let mut rays = Vec::new();
    while !r.is_empty() && rays.len() < MAX_RAYS {
        let mut f = [0.0f32; 8];
        for x in &mut f {
            *x = field(&mut r);
        }
        rays.push(Ray::new([f[0], f[1], f[2]], [f[4], f[5], f[6]], f[3], f[7]));
    }
    rays
}

fn field(r: &mut Reader<'_>) -> f32 {
    match r.u8() {
        RAW => f32::from_bits(r.u32()),
        tag if tag < GRID_FIRST => SPECIALS[usize::from(tag)],
        tag => f32::from(i16::from(tag) - i16::from(GRID_ZERO)) * 0.25,
    }
}

/// The input that [`trace`] decodes to `rays` (each field by its shortest
/// tag), for writing seeds.
#[must_use]
pub fn encode_rays(rays: &[Ray]) -> Vec<u8> {
    let mut out = Vec::new();
    for ray in rays {
        let [ox, oy, oz] = ray.origin;
        let [dx, dy, dz] = ray.dir;
        for x in [ox, oy, oz, ray.tmin, dx, dy, dz, ray.tmax] {
            if let Some(i) = SPECIALS.iter().position(|s| s.to_bits() == x.to_bits()) {
                out.push(i as u8);
            } else if let Some(tag) = grid_tag(x) {
                out.push(tag);
            } else {
                out.push(RAW);
                out.extend_from_slice(&x.to_bits().to_le_bytes());
            }
        }
    }
    out
}

fn grid_tag(x: f32) -> Option<u8> {
    let q = x * 4.0;
    let tag = q + f32::from(GRID_ZERO);
    (q == q.trunc() && tag >= f32::from(GRID_FIRST) && tag < f32::from(RAW)).then_some(tag as u8)
}

/// The fixed soup the `trace` blobs are baked from: a closed unit cube (rays
/// through its shared edges and vertices must not leak), a 2×2 grid of
/// squares sharing a centre vertex, a sliver, a zero-area triangle, a tilted
/// triangle, one with denormal extent, one with huge coordinates and one
/// spanning ±f32::MAX (whose vertex − origin differences overflow `f32`).
#[must_use]
pub fn soup() -> Vec<Triangle> {
    let mut tris = Vec::new();
    let mut quad = |a: [f32; 3], b: [f32; 3], c: [f32; 3], d: [f32; 3]| {
        tris.push(Triangle::new(a, b, c));
        tris.push(Triangle::new(a, c, d));
    };
    let p = |i: u32| [(i & 1) as f32, (i >> 1 & 1) as f32, (i >> 2 & 1) as f32];
    for [a, b, c, d] in crate::check::CUBE_FACES {
        quad(p(a), p(b), p(c), p(d));
    }
    for (x, y) in [(-1.0, -1.0), (0.0, -1.0), (-1.0, 0.0), (0.0, 0.0)] {
        quad(
            [x, y, 2.0],
            [x + 1.0, y, 2.0],
            [x + 1.0, y + 1.0, 2.0],
            [x, y + 1.0, 2.0],
        );
    }
    tris.push(Triangle::new([2.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3.0, 1e-7, 0.0]));
    tris.push(Triangle::new([2.0, 2.0, 2.0], [3.0, 3.0, 3.0], [4.0, 4.0, 4.0]));
    tris.push(Triangle::new(
        [-3.0, -3.0, -1.0],
        [3.0, -3.0, -1.5],
        [0.0, 3.0, -0.5],
    ));
    tris.push(Triangle::new(
        [1e-40, 0.0, 3.0],
        [2e-40, 0.0, 3.0],
        [1e-40, 1e-40, 3.0],
    ));
    tris.push(Triangle::new(
        [-1e30, -1e30, -10.0],
        [1e30, -1e30, -10.0],
        [0.0, 1e30, -10.0],
    ));
    tris.push(Triangle::new(
        [-f32::MAX, -f32::MAX, -20.0],
        [f32::MAX, -f32::MAX, f32::MAX],
        [0.0, f32::MAX, -f32::MAX],
    ));
    tris
}

/// The blobs every `trace` input runs through, baked on first use.
pub(crate) fn blobs() -> &'static [BlobBytes] {
    static BLOBS: OnceLock<Vec<BlobBytes>> = OnceLock::new();
    BLOBS.get_or_init(|| {
        let soup = soup();
        let bake = |max_leaf_size, kernel, mix: bool| {
            let config = SahConfig {
                max_leaf_size,
                kernel,
                ..SahConfig::default()
            };
            let mut bvh = build_sah(&soup, &config).expect("the fixed soup builds");
            if mix {
                bvh.set_kernels(|i, _| Kernel::ALL[i % 4]);
            }
            encode_blob(bvh.view()).expect("the fixed soup encodes")
        };
        vec![
            bake(1, Kernel::LeftFirst, false),
            bake(1, Kernel::LeftFirst, true),
            bake(8, Kernel::BackToFront, false),
        ]
    })
}

//! The seed inputs committed under `fuzz/corpus/<target>/seed-<name>`,
//! made from small procedural soups and hand-written texts (no shared data).
//! `tests/tests/fuzz_replay.rs` replays them from memory as well and writes
//! them with `cargo test -p srdh-tests --test fuzz_replay -- --ignored`.

use crate::bake::{flags, BakeCase, RayCase};
use crate::blob::FIX_HEADER;
use crate::trace::{blobs, encode_rays, soup};
use srdh_build::allhits::AllHits;
use srdh_build::blob::encode_blob;
use srdh_build::sah::{build_sah, SahConfig};
use srdh_build::srdh::{build_srdh, SrdhConfig};
use srdh_build::tree::Bvh;
use srdh_core::{Kernel, Ray, Triangle};

/// One seed input.
#[derive(Clone, Debug)]
pub struct Seed {
    /// The target it is for.
    pub target: &'static str,
    /// Its file name under `fuzz/corpus/<target>/`.
    pub name: String,
    /// Its bytes.
    pub bytes: Vec<u8>,
}

/// Every seed, for every target.
#[must_use]
pub fn all() -> Vec<Seed> {
    let mut seeds = Vec::new();
    let mut add = |target, name: &str, bytes| {
        seeds.push(Seed {
            target,
            name: format!("seed-{name}"),
            bytes,
        })
    };
    for (name, bytes) in blob_seeds() {
        add("blob", name, bytes);
    }
    for (name, rays) in trace_seeds() {
        add("trace", name, encode_rays(&rays));
    }
    // The trace seeds' rays refitted from, with two passes of all kernels,
    // one of left/right, and none.
    for (control, (name, rays)) in [0b010, 0b101, 0b000, 0b110].into_iter().zip(trace_seeds()) {
        add("refit", name, [&[control][..], &encode_rays(&rays)].concat());
    }
    for (name, case) in bake_seeds() {
        add("bake", name, case.encode());
    }
    for (name, toml, obj) in SCENES {
        add("scene", name, [toml.as_bytes(), b"\0", obj.as_bytes()].concat());
    }
    for (name, bytes) in gltf_seeds() {
        add("gltf", name, bytes);
    }
    seeds
}

/// glTF files: a GLB whose nodes translate, rotate, scale and transform by
/// a matrix a triangle list, a strip, and a fan with a sparse position;
/// the same as JSON with its buffer in a data URI; and a GLB of a point
/// primitive beside an index past the last vertex.
fn gltf_seeds() -> Vec<(&'static str, Vec<u8>)> {
    use srdh_build::gltf::glb_bytes;
    let square: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
    let mut bin: Vec<u8> = square.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
    bin.extend([0u16, 1, 2, 2, 1, 3].iter().flat_map(|i| i.to_le_bytes()));
    bin.extend([0u8, 1, 2, 3, 2, 0, 0, 0]);
    bin.extend([5.0f32, 6.0, 7.0].iter().flat_map(|x| x.to_le_bytes()));
    let views = r#""bufferViews":[{"buffer":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":12},{"buffer":0,"byteOffset":60,"byteLength":4},{"buffer":0,"byteOffset":64,"byteLength":1},{"buffer":0,"byteOffset":68,"byteLength":12}]"#;
    let accessors = r#""accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},{"bufferView":1,"componentType":5123,"count":6,"type":"SCALAR"},{"bufferView":2,"componentType":5121,"count":4,"type":"SCALAR"},{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[5,6,7],"sparse":{"count":1,"indices":{"bufferView":3,"componentType":5121},"values":{"bufferView":4}}}]"#;
    let scene = r#""scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"translation":[1,2,3],"children":[1,2]},{"rotation":[0,0,0.7071068,0.7071068],"scale":[2,2,2],"mesh":0},{"matrix":[0,1,0,0,1,0,0,0,0,0,1,0,0,0,5,1],"mesh":1}],"meshes":[{"name":"square","primitives":[{"attributes":{"POSITION":0},"indices":1},{"attributes":{"POSITION":0},"indices":2,"mode":5}]},{"name":"fan","primitives":[{"attributes":{"POSITION":3},"mode":6}]}]"#;
    let document = |buffer: String| {
        format!(r#"{{"asset":{{"version":"2.0"}},{scene},"buffers":[{buffer}],{views},{accessors}}}"#)
    };
    let glb = document(format!(r#"{{"byteLength":{}}}"#, bin.len()));
    let json = document(format!(
        r#"{{"byteLength":{},"uri":"data:application/octet-stream;base64,{}"}}"#,
        bin.len(),
        base64(&bin)
    ));
    let refused = format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0,1]}}],"nodes":[{{"mesh":0}},{{"mesh":1}}],"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"mode":0}}]}},{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],"buffers":[{{"byteLength":{}}}],{views},"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},{{"bufferView":2,"componentType":5121,"count":3,"type":"SCALAR"}}]}}"#,
        bin.len()
    );
    vec![
        (
            "hierarchy-list-strip-fan-sparse",
            glb_bytes(&glb, &bin).expect("a small GLB"),
        ),
        ("data-uri", json.into_bytes()),
        (
            "points-primitive",
            glb_bytes(&refused, &bin).expect("a small GLB"),
        ),
    ]
}

/// Standard base64 with padding.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = u32::from(b[0]) << 16 | u32::from(b[1]) << 8 | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(char::from(ALPHABET[(n >> (18 - 6 * k) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn with_control(control: u8, bvh: &Bvh) -> Vec<u8> {
    let blob = encode_blob(bvh.view()).expect("a seed tree encodes");
    [&[control][..], &blob[..]].concat()
}

fn cube() -> Vec<Triangle> {
    soup()[..12].to_vec()
}

fn blob_seeds() -> Vec<(&'static str, Vec<u8>)> {
    let leaf1 = SahConfig {
        max_leaf_size: 1,
        ..SahConfig::default()
    };
    let one = [Triangle::new([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0])];
    let mut cube_mixed = build_sah(&cube(), &leaf1).expect("the cube builds");
    cube_mixed.set_kernels(|i, _| Kernel::ALL[i % 4]);
    let grid = squares(3);
    let rays: Vec<Ray> = (0..8)
        .map(|i| Ray::new([i as f32 * 0.5, 0.5, -1.0], [0.0, 0.0, 10.0], 0.0, 1.0))
        .collect();
    let sah = build_sah(&grid, &leaf1).expect("the grid builds");
    let hits = AllHits::trace(&sah, &rays);
    let config = SrdhConfig {
        sah: leaf1,
        ..SrdhConfig::default()
    };
    let srdh = build_srdh(&grid, &sah, &rays, &hits, &config).expect("the grid builds");
    // The cube with the root's box shrunk (max.x = 0.5) and the header
    // fix-up on: a valid archive of an invalid tree.
    let mut corrupt = with_control(FIX_HEADER | 0x0f, &cube_mixed);
    let root = &cube_mixed.nodes()[0];
    let pattern: Vec<u8> = [root.min, root.max]
        .iter()
        .zip([root.index, root.meta])
        .flat_map(|(corner, word)| {
            corner
                .iter()
                .flat_map(|x| x.to_le_bytes())
                .chain(word.to_le_bytes())
        })
        .collect();
    let at = corrupt
        .windows(pattern.len())
        .position(|w| w == pattern)
        .expect("the root node is in the blob");
    corrupt[at + 16..at + 20].copy_from_slice(&0.5f32.to_le_bytes());
    let leaf8 = blobs()[2].to_vec();
    vec![
        (
            "single-triangle",
            with_control(0, &build_sah(&one, &leaf1).expect("one triangle builds")),
        ),
        (
            "empty-tree",
            with_control(3, &build_sah(&[], &leaf1).expect("nothing builds")),
        ),
        ("cube-mixed-kernels", with_control(5, &cube_mixed)),
        ("squares-srdh", with_control(FIX_HEADER, &srdh)),
        ("trace-soup-leaf8", [&[0][..], &leaf8[..]].concat()),
        ("cube-root-box-shrunk", corrupt),
    ]
}

/// `n` unit squares side by side along x, in the plane z = 0.
fn squares(n: u32) -> Vec<Triangle> {
    (0..n)
        .flat_map(|i| {
            let x = i as f32;
            [
                Triangle::new([x, 0.0, 0.0], [x + 1.0, 0.0, 0.0], [x + 1.0, 1.0, 0.0]),
                Triangle::new([x, 0.0, 0.0], [x + 1.0, 1.0, 0.0], [x, 1.0, 0.0]),
            ]
        })
        .collect()
}

fn trace_seeds() -> Vec<(&'static str, Vec<Ray>)> {
    let inf = f32::INFINITY;
    let r = Ray::new;
    vec![
        (
            "cube-faces",
            vec![
                r([0.5, 0.5, -1.0], [0.0, 0.0, 1.0], 0.0, 1.0), // ends on the z = 0 face
                r([0.5, 0.5, -1.0], [0.0, 0.0, 1.0], 0.0, 0.75), // stops short
                r([-1.0, 0.25, 0.75], [4.0, 0.0, 0.0], 0.0, 1.0),
                r([0.5, 2.5, 0.5], [0.0, -1.0, 0.0], 1.5, 1.5), // exactly at tmin = tmax
                r([0.5, 0.5, 0.5], [0.0, 0.0, 1.0], 0.0, inf),  // from inside
            ],
        ),
        (
            "shared-edges-and-vertices",
            vec![
                r([0.0, 0.5, -1.0], [0.0, 0.0, 1.0], 0.0, inf), // along a cube edge line
                r([0.5, 0.5, -1.0], [-0.0, -0.0, 1.0], 0.0, inf), // through a quad's diagonal
                r([0.0, 0.0, 5.0], [0.0, 0.0, -1.0], 0.0, 3.0), // the grid's centre vertex
                r([1.0, 1.0, 3.0], [-0.25, -0.25, -1.0], 0.0, inf),
                r([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0], 0.0, inf), // through two cube corners
            ],
        ),
        (
            "special-values",
            vec![
                r([f32::NAN, 0.0, 0.0], [0.0, 0.0, 1.0], 0.0, inf),
                r([0.5, 0.5, -1.0], [0.0, 0.0, inf], 0.0, 1.0),
                r(
                    [0.5, 0.5, -1.0],
                    [f32::from_bits(1), f32::from_bits(1), 1.0],
                    0.0,
                    inf,
                ),
                r([0.5, 0.5, -1e38], [0.0, 0.0, 1e38], 0.0, 2.0),
                r([0.5, 0.5, 1e38], [-0.0, -0.0, -f32::MAX], 0.0, inf),
                r([0.5, 0.5, -1.0], [0.0, 0.0, 1.0], -inf, inf),
                r([0.5, 0.5, -1.0], [0.0, 0.0, 1.0], 2.0, 1.0),
                r([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.0, inf),
                r([0.5, 0.5, -1.0], [0.0, 0.0, 1.0], f32::NAN, inf),
            ],
        ),
        (
            "odd-triangles",
            vec![
                r([2.5, 1e-8, -1.0], [0.0, 0.0, 1.0], 0.0, inf), // the sliver
                r([3.0, 3.0, -1.0], [0.0, 0.0, 1.0], 0.0, inf),  // the zero-area triangle
                r([1.5e-40, 1e-41, 4.0], [0.0, 0.0, -1.0], 0.0, inf), // the denormal one
                r([0.0, 0.0, -20.0], [0.0, 0.0, 1.0], 0.0, inf), // the huge one
                r([0.1, 0.2, 0.3], [0.7, -0.3, 0.9], 0.0, 9.0),  // raw bits
            ],
        ),
    ]
}

fn ray(origin: [i8; 3], dir_mode: u8, dir: [i8; 3], tmin: u8, tmax: u8) -> RayCase {
    RayCase {
        origin,
        half: 0,
        dir_mode,
        dir,
        tmin,
        tmax,
    }
}

fn bake_seeds() -> Vec<(&'static str, BakeCase)> {
    // Cube [0, 2]^3 on the grid, twelve triangles.
    let c = |i: u32| {
        [
            (i & 1) as i16 * 2,
            (i >> 1 & 1) as i16 * 2,
            (i >> 2 & 1) as i16 * 2,
        ]
    };
    let mut cube = Vec::new();
    for [a, b, cc, d] in crate::check::CUBE_FACES {
        let (a, b, cc, d) = (c(a), c(b), c(cc), c(d));
        cube.push([a, b, cc].concat().try_into().expect("nine"));
        cube.push([a, cc, d].concat().try_into().expect("nine"));
    }
    // Axis rays (mode: axis | 4 negative | length index << 3) through face
    // centres, edges and corners, tmin 0, tmax index 2 (inf) or 1 (one).
    let cube_rays = vec![
        ray([1, 1, -3], 2, [0; 3], 0, 2),
        ray([0, 1, -3], 2, [0; 3], 0, 2),
        ray([2, 2, 5], 2 | 4, [0; 3], 0, 2),
        ray([-3, 0, 0], 0 | 1 << 3, [0; 3], 0, 1),
        ray([1, 5, 1], 1 | 4 | 0x40, [0; 3], 0, 2),
        ray([-1, -1, -1], 0x80, [1, 1, 1], 0, 2),
        ray([3, 3, 3], 0x80, [-1, -1, -1], 0, 6),
        ray([1, 1, 1], 0x80, [0, 0, 0], 0, 2),
    ];
    let base = BakeCase {
        bins: 7,  // 32
        leaf: 0,  // 1
        depth: 0, // MAX_DEPTH
        train: 255,
        look: 7, // eight candidates wherever a ray visits
        ..BakeCase::default()
    };
    // Parallel squares z = 0, 2, 4, 6 of side 4.
    let mut stack = Vec::new();
    for z in [0, 2, 4, 6] {
        stack.push([0, 0, z, 4, 0, z, 4, 4, z]);
        stack.push([0, 0, z, 4, 4, z, 0, 4, z]);
    }
    let stack_rays = (0..6)
        .map(|i| RayCase {
            half: (i % 2) as u8 * 3,
            // Along +z, length 2, tmax inf, 1 or 3.
            ..ray(
                [i - 1, i, -1],
                2 | 1 << 3,
                [0; 3],
                0,
                [2, 1, 13][(i % 3) as usize],
            )
        })
        .collect();
    let same: Vec<[i16; 9]> = (0..20)
        .map(|i| {
            if i % 5 == 0 {
                [0, 0, 0, 1, 1, 1, 2, 2, 2]
            } else {
                [0, 0, 0, 3, 0, 0, 0, 3, 0]
            }
        })
        .collect();
    let sixteen: Vec<[i16; 9]> = (0..16).map(|i| [i, 0, 0, i + 1, 0, 0, i, 1, 0]).collect();
    let mut seventeen = sixteen.clone();
    seventeen.push([20, 0, 0, 21, 0, 0, 20, 1, 0]);
    let flat_rays = vec![
        ray([0, 0, -2], 2, [0; 3], 0, 2),
        ray([8, 0, 3], 2 | 4, [0; 3], 0, 2),
    ];
    let wide = vec![
        [-30000, -30000, 100, 30000, -30000, 100, 0, 30000, 100],
        [-30000, -30000, -100, 0, 30000, 200, 30000, -30000, 300],
        [5, 5, 5, 6, 5, 5, 5, 6, 5],
    ];
    vec![
        (
            "cube-axis-rays",
            BakeCase {
                triangles: cube.clone(),
                rays: cube_rays.clone(),
                ..base.clone()
            },
        ),
        (
            "stacked-squares-literal-full-bake",
            BakeCase {
                leaf: 1,
                flags: flags::LITERAL | flags::FULL_BAKE | flags::RAY_LEAVES | 2 << flags::PASSES_SHIFT | 3,
                triangles: stack,
                rays: stack_rays,
                train: 4,
                ..base.clone()
            },
        ),
        (
            "coincident-centroids",
            BakeCase {
                depth: 6, // 6 levels: 32 leaves
                triangles: same,
                rays: cube_rays.clone(),
                ..base.clone()
            },
        ),
        (
            "at-depth-capacity",
            BakeCase {
                depth: 5, // 5 levels: 16 leaves of one
                bins: 0,  // 2
                triangles: sixteen,
                rays: flat_rays.clone(),
                ..base.clone()
            },
        ),
        (
            "over-depth-capacity",
            BakeCase {
                depth: 5,
                triangles: seventeen,
                rays: flat_rays,
                ..base.clone()
            },
        ),
        (
            "invalid-bins",
            BakeCase {
                bins: 11, // 0
                triangles: cube.clone(),
                ..base.clone()
            },
        ),
        (
            "wide-scaled-zero-costs",
            BakeCase {
                flags: flags::WIDE | 1 << flags::PASSES_SHIFT,
                scale: 5, // 2^60
                traversal_cost: 1,
                triangle_cost: 1,
                sah_weight: 1,
                triangles: wide,
                rays: vec![
                    ray([0, 0, -128], 2 | 4 << 3, [0; 3], 0, 2),
                    ray([0, 0, 0], 0x80, [0, 0, 1], 10, 2),
                ],
                ..base
            },
        ),
    ]
}

/// `(name, scene.toml, OBJ)`.
const SCENES: [(&str, &str, &str); 7] = [
    (
        "point-and-quad-lights",
        r#"mesh = "room.obj"
[camera]
eye = [0, 1, 4]
target = [0, 1, 0]
up = [0, 1, 0]
fov_y_deg = 50
[[lights]]
kind = "point"
position = [0.5, 1.8, 0.5]
[[lights]]
kind = "quad"
corner = [-0.25, 1.99, -0.25]
edge_u = [0.5, 0, 0]
edge_v = [0, 0, 0.5]
"#,
        "# a floor quad, a back wall and a floating triangle
v -1 0 -1
v 1 0 -1
v 1 0 1
v -1 0 1
v -1 2 -1
v 1 2 -1
f 1 2 3 4
f 1 5 6 2
v 0 1 0
v 0.5 1 0
v 0 1 0.5
f 7 8 9
",
    ),
    (
        "groups-and-face-formats",
        "mesh = \"m.obj\"\ncamera = { eye = [3, 3, 3], target = [0, 0, 0], up = [0, 0, 1], fov_y_deg = 90.0 }\nlights = [{ kind = \"point\", position = [0, 5, 0] }]\n",
        "mtllib missing.mtl
o first
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vn 0 0 1
usemtl red
f 1/1/1 2/2/1 3/3/1
g second
f -4//1 -2//1 -1//1
o third
v 0 0 1 1.0
v 1 0 1
v 0 1 1
f 5/1 6/2 7/3
l 1 2
p 3
f 1 2
",
    ),
    (
        "face-index-out-of-bounds",
        "mesh = \"x.obj\"\n[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\nfov_y_deg = 45\n[[lights]]\nkind = \"point\"\nposition = [1, 1, 1]\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\ng next\nf 1 2 3\n",
    ),
    (
        "non-finite-vertex",
        "mesh = \"x.obj\"\n[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\nfov_y_deg = 45\n[[lights]]\nkind = \"point\"\nposition = [1, 1, 1]\n",
        "v 1e39 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 0\nf 1 2 3\nf 4 2 3\n",
    ),
    (
        "unknown-field",
        "mesh = \"x.obj\"\nshading = \"smooth\"\n[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\nfov_y_deg = 45\n[[lights]]\nkind = \"point\"\nposition = [1, 1, 1]\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    ),
    (
        "invalid-values",
        "mesh = \"\"\n[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 5]\nup = [0, 0, 1]\nfov_y_deg = 180\n[[lights]]\nkind = \"spot\"\nposition = [1e300, 1, 1]\n",
        "v 0 0 0\n",
    ),
    (
        "degenerate-quad-light",
        "mesh = \"x.obj\"\n[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\nfov_y_deg = 45\n[[lights]]\nkind = \"quad\"\ncorner = [0, 0, 0]\nedge_u = [1, 0, 0]\nedge_v = [2, 0, 0]\n",
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
    ),
];

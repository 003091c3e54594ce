//! Helpers shared by the workspace-level integration tests (`srdh_tests::…`
//! in each): where the shared data is, a seeded generator, random soups and
//! rays, the check that every traversal agrees, and hand-made tree layouts.

use srdh_build::sah::{build_sah, SahConfig};
use srdh_build::tree::Bvh;
use srdh_core::{
    occluded, occluded_brute_force, occluded_counted, occluded_reference, BvhView, Kernel, Node, PreparedRay,
    Ray, Triangle,
};
use std::path::PathBuf;

/// The shared test data beside the project (`../shared`), or `None` with a
/// printed note saying the test is skipped. A user's machine has no such
/// folder; CI and developers do.
#[must_use]
pub fn shared_dir(test: &str) -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared");
    if dir.join("FORMATS.md").is_file() {
        Some(dir)
    } else {
        eprintln!("skipping {test}: ../shared (the real scenes and reference answers) is not present");
        None
    }
}

/// The scenes that have reference ray sets, sorted by name.
#[must_use]
pub fn reference_scenes(shared: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(shared.join("rays"))
        .map(|dir| {
            dir.filter_map(Result::ok)
                .filter(|e| e.path().join("eval256.rays").is_file())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// SplitMix64: a tiny seeded generator, so every "random" case is replayable
/// from its seed.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// Uniform integer in `lo..=hi`.
    pub fn int(&mut self, lo: i32, hi: i32) -> i32 {
        lo + self.below((hi - lo + 1) as usize) as i32
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }

    pub fn chance(&mut self, p: f32) -> bool {
        self.unit() < p
    }

    pub fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }

    pub fn point(&mut self, lo: f32, hi: f32) -> [f32; 3] {
        [self.range(lo, hi), self.range(lo, hi), self.range(lo, hi)]
    }
}

/// `n` triangles of mixed shapes in `[-extent, extent]³`: mostly small ones,
/// some large, slivers and zero-area ones among them.
pub fn random_soup(rng: &mut Rng, n: usize, extent: f32) -> Vec<Triangle> {
    (0..n)
        .map(|_| {
            let a = rng.point(-extent, extent);
            let size = extent * rng.pick(&[0.01, 0.05, 0.1, 0.5]);
            let offset = |rng: &mut Rng| {
                let d = rng.point(-size, size);
                [a[0] + d[0], a[1] + d[1], a[2] + d[2]]
            };
            let b = offset(rng);
            let c = match rng.below(8) {
                // Zero area.
                0 => a,
                // Collinear.
                1 => [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0, (a[2] + b[2]) / 2.0],
                _ => offset(rng),
            };
            Triangle::new(a, b, c)
        })
        .collect()
}

/// A ray from somewhere in `[-extent, extent]³` towards a point on (or near)
/// a random triangle of `triangles`, or in a random direction.
pub fn random_ray(rng: &mut Rng, triangles: &[Triangle], extent: f32) -> Ray {
    let origin = rng.point(-extent, extent);
    let dir = if !triangles.is_empty() && rng.chance(0.7) {
        let t = triangles[rng.below(triangles.len())];
        let (u, v) = (rng.range(-0.1, 1.0), rng.range(-0.1, 1.0));
        let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
        let w = 1.0 - u - v;
        let target: [f32; 3] = core::array::from_fn(|k| w * t.v[0][k] + u * t.v[1][k] + v * t.v[2][k]);
        core::array::from_fn(|k| target[k] - origin[k])
    } else {
        rng.point(-1.0, 1.0)
    };
    let tmax = rng.pick(&[f32::INFINITY, 1.0, 0.5, 2.0]);
    Ray::new(origin, dir, 0.0, tmax)
}

/// Build an SAH tree, panicking with the configuration on failure.
pub fn build(triangles: &[Triangle], config: &SahConfig) -> Bvh {
    build_sah(triangles, config).unwrap_or_else(|e| panic!("build_sah failed with {config:?}: {e}"))
}

/// Assert that the fast traversal, its counted twin, the recursive reference
/// and brute force over `triangles` agree exactly on `ray`, and that the
/// counts are those of the reference and bounded by the tree's size.
/// Returns the answer.
pub fn assert_agree(view: &BvhView<'_>, triangles: &[Triangle], ray: &Ray) -> bool {
    let fast = occluded(view, ray);
    let (counted, stats) = occluded_counted(view, ray);
    let (reference, reference_stats) = occluded_reference(view, ray);
    let brute = occluded_brute_force(triangles, ray);
    if fast != brute {
        let prepared = PreparedRay::new(ray);
        let hits: Vec<(f32, Triangle)> = triangles
            .iter()
            .filter_map(|t| t.intersect(&prepared).map(|hit| (hit, *t)))
            .collect();
        panic!("occluded is {fast}, brute force {brute} for {ray:?}; triangles hit: {hits:?}");
    }
    assert_eq!(counted, fast, "occluded_counted vs occluded for {ray:?}");
    assert_eq!(reference, fast, "occluded_reference vs occluded for {ray:?}");
    assert_eq!(stats, reference_stats, "counted vs reference stats for {ray:?}");
    assert!(stats.nodes <= view.nodes().len() as u64, "{stats:?} for {ray:?}");
    assert!(
        stats.triangles <= view.triangles().len() as u64,
        "{stats:?} for {ray:?}"
    );
    fast
}

/// `⌈log₂ ⌈n / max_leaf⌉⌉`: the fewest splits below the root that leaves of
/// at most `max_leaf` triangles need (what `build_sah` checks against
/// `max_depth`).
pub fn levels_needed(n: usize, max_leaf: u32) -> usize {
    let leaves = n.div_ceil(max_leaf as usize);
    if leaves <= 1 {
        0
    } else {
        (leaves - 1).ilog2() as usize + 1
    }
}

/// The shape of a hand-made tree.
#[derive(Clone, Debug)]
pub enum Shape {
    /// A leaf of this many triangles.
    Leaf(u32),
    /// An inner node split on `axis` with `kernel`.
    Inner(srdh_core::Axis, Kernel, Box<Shape>, Box<Shape>),
}

/// Lay `shape` out in pair preorder, every box `[min, max]`, leaves taking
/// consecutive triangle ranges in preorder: the canonical layout
/// `BvhView::new` accepts.
pub fn layout(shape: &Shape, min: [f32; 3], max: [f32; 3]) -> Vec<Node> {
    fn place(
        shape: &Shape,
        slot: usize,
        nodes: &mut Vec<Node>,
        next: &mut u32,
        min: [f32; 3],
        max: [f32; 3],
    ) {
        match shape {
            Shape::Leaf(count) => {
                nodes[slot] = Node::leaf(min, max, *next, *count);
                *next += count;
            }
            Shape::Inner(axis, kernel, left, right) => {
                let pair = nodes.len();
                nodes.push(Node::leaf(min, max, 0, 1));
                nodes.push(Node::leaf(min, max, 0, 1));
                nodes[slot] = Node::inner(min, max, pair as u32, *axis, *kernel);
                place(left, pair, nodes, next, min, max);
                place(right, pair + 1, nodes, next, min, max);
            }
        }
    }
    let mut nodes = vec![Node::leaf(min, max, 0, 1)];
    let mut next = 0;
    place(shape, 0, &mut nodes, &mut next, min, max);
    nodes
}

/// A chain of `inner` inner nodes, each with one leaf child and one inner
/// child (the last has two leaves), so the tree has `inner + 1` levels. The
/// inner child is on the left when `inner_left`.
pub fn chain(inner: usize, inner_left: bool, kernel: Kernel) -> Shape {
    let mut shape = Shape::Leaf(1);
    for _ in 0..inner {
        let (l, r) = if inner_left {
            (shape, Shape::Leaf(1))
        } else {
            (Shape::Leaf(1), shape)
        };
        shape = Shape::Inner(srdh_core::Axis::X, kernel, Box::new(l), Box::new(r));
    }
    shape
}

/// Vector arithmetic in f64, for the independent computations hits are
/// checked against.
pub mod f64v {
    /// `x − y`.
    pub fn sub(x: [f64; 3], y: [f64; 3]) -> [f64; 3] {
        [x[0] - y[0], x[1] - y[1], x[2] - y[2]]
    }

    /// `x × y`.
    pub fn cross(x: [f64; 3], y: [f64; 3]) -> [f64; 3] {
        [
            x[1] * y[2] - x[2] * y[1],
            x[2] * y[0] - x[0] * y[2],
            x[0] * y[1] - x[1] * y[0],
        ]
    }

    /// `x · y`.
    pub fn dot(x: [f64; 3], y: [f64; 3]) -> f64 {
        x[0] * y[0] + x[1] * y[1] + x[2] * y[2]
    }
}

//! Top levels over baked trees: prototypes (blobs, or any [`BvhView`])
//! placed by affine transforms under a tree of their own, which
//! `srdh_core::instance` traces.
//!
//! - [`TopLevel::build`] makes the top tree by the SAH build
//!   ([`build_sah`]) over one stand-in triangle per instance,
//!   `(min, max, max)` for the instance's
//!   [`world_bounds`](Instance::world_bounds): its bounds are that box, so
//!   leaves of one stand-in each are boxed exactly as
//!   [`TopLevelView::new`] requires. Inner nodes visit the child nearer the
//!   ray's origin first (front-to-back on the split axis), the rule
//!   [`choose_kernels`](crate::kernels::choose_kernels) gives nodes that no
//!   ray tells apart.
//! - [`TopLevel::choose_kernels`] chooses the top level's own kernels from
//!   training rays, by the same solver as a bake's: the exact cost of the
//!   rays, a leaf's cost being the box and triangle tests its prototype's
//!   traversal makes for the object-space ray.
//!
//! A top level is not stored: it is rebuilt from its instances when loaded,
//! or whenever a prop moves, which takes milliseconds for thousands of
//! instances (docs/instances.md has the figures).
//!
//! ```
//! use srdh_build::instances::TopLevel;
//! use srdh_build::sah::{build_sah, SahConfig};
//! use srdh_core::{instance, Instance, Ray, Triangle};
//! let prop = build_sah(
//!     &[Triangle::new([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])],
//!     &SahConfig::default(),
//! )
//! .unwrap();
//! // Two copies of the prop: one where it was modelled, one moved 3 along x.
//! let moved = [[1.0, 0.0, 0.0, 3.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]];
//! let instances = [
//!     Instance::new([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]], 0).unwrap(),
//!     Instance::new(moved, 0).unwrap(),
//! ];
//! let mut top = TopLevel::build(&[prop.view()], &instances).unwrap();
//! let rays = [Ray::new([3.25, 0.25, -1.0], [0.0, 0.0, 2.0], 0.0, 1.0)];
//! top.choose_kernels(&rays);
//! assert!(instance::occluded(&top.view(), &rays[0]));
//! ```

use crate::error::BuildError;
use crate::kernels::{choose_orders, model_costs_of, Costs, Leaves};
use crate::sah::{build_sah, SahConfig};
use crate::srdh::KernelSet;
use crate::tree::Bvh;
use rayon::prelude::*;
use srdh_core::visit::{traverse_top, LeftFirst, Step};
use srdh_core::{
    BvhView, Instance, Kernel, Node, PreparedRay, Ray, TopLevelError, TopLevelView, Triangle, MAX_TRIANGLES,
};

/// Why instances do not make a [`TopLevel`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum InstancesError {
    /// An instance is invalid; [`TopLevelError::Instance`] numbers it in
    /// input order.
    #[error("{0}")]
    Invalid(#[from] TopLevelError),
    /// The SAH build over the instances' boxes failed (too many instances).
    #[error("the top-level build failed: {0}")]
    Build(#[from] BuildError),
}

/// A top level, owned: the top tree and the instances in its leaf order,
/// with the prototypes they place (borrowed views, as a [`TopLevelView`]
/// takes them). [`TopLevel::view`] lends it to the traversal.
#[derive(Clone, Debug)]
pub struct TopLevel<'a> {
    /// An SAH tree over the instances' stand-in triangles (see the module
    /// docs), leaves of one each.
    tree: Bvh,
    instances: Vec<Instance>,
    prototypes: Vec<BvhView<'a>>,
}

impl<'a> TopLevel<'a> {
    /// Build the top tree over `instances`, each placing one of
    /// `prototypes`, with front-to-back kernels on the split axes.
    ///
    /// # Errors
    /// [`InstancesError::Invalid`] naming the first instance (in input
    /// order) that fails [`Instance::check`], or [`InstancesError::Build`]
    /// for more instances than a tree indexes.
    pub fn build(prototypes: &[BvhView<'a>], instances: &[Instance]) -> Result<TopLevel<'a>, InstancesError> {
        if instances.len() > MAX_TRIANGLES as usize {
            return Err(BuildError::TooManyTriangles {
                count: instances.len(),
                limit: MAX_TRIANGLES,
            }
            .into());
        }
        let stand_ins = instances
            .iter()
            .enumerate()
            .map(|(i, instance)| {
                let (min, max) = instance
                    .check(prototypes)
                    .map_err(|error| TopLevelError::Instance {
                        instance: i as u32,
                        error,
                    })?;
                Ok(Triangle::new(min, max, max))
            })
            .collect::<Result<Vec<_>, TopLevelError>>()?;
        let config = SahConfig {
            max_leaf_size: 1,
            kernel: Kernel::FrontToBack,
            ..SahConfig::default()
        };
        let tree = build_sah(&stand_ins, &config)?;
        let instances = tree
            .source_index()
            .iter()
            .map(|&i| instances[i as usize])
            .collect();
        let top = TopLevel {
            tree,
            instances,
            prototypes: prototypes.to_vec(),
        };
        // What `view` relies on: a builder bug is an error here, not a
        // wrong answer later.
        TopLevelView::new(top.tree.nodes(), &top.instances, &top.prototypes)?;
        Ok(top)
    }

    /// The checked view the traversal takes.
    #[must_use]
    pub fn view(&self) -> TopLevelView<'_> {
        // SAFETY: the arrays are private and `build` checked them with
        // `TopLevelView::new`; the only change since, `choose_kernels`,
        // sets inner nodes' kernel and kernel axis bits, and every kernel
        // on every axis is valid.
        unsafe {
            TopLevelView::new_unchecked(
                self.tree.nodes(),
                &self.instances,
                &self.prototypes,
                self.tree.depth(),
            )
        }
    }

    /// Choose every top node's kernel and kernel axis from `rays`, as
    /// [`choose_kernels`](crate::kernels::choose_kernels) does for a bake
    /// (all four kernels, direction kernels on any axis, two passes), where
    /// an instance's leaf costs its box test plus the box and triangle
    /// tests of its prototype's binary traversal of the object-space ray
    /// ([`srdh_core::instance::occluded_counted`]'s measure). Only the
    /// order changes, never an answer.
    pub fn choose_kernels(&mut self, rays: &[Ray]) {
        let prepared: Vec<PreparedRay> = rays.par_iter().map(PreparedRay::new).collect();
        let entered = Entered::trace(self, rays, &prepared);
        let chosen = choose_orders(
            self.tree.nodes(),
            &prepared,
            &entered,
            KernelSet::All,
            Costs::default(),
            2,
        );
        self.tree.set_kernels_on(|i, _| chosen[i]);
    }

    /// The cost model's `C(root, r)` of every ray under the top level's
    /// kernels: what [`srdh_core::instance::occluded_counted`] counts
    /// ([`TopLevelStats::tests`](srdh_core::TopLevelStats::tests)), for
    /// checking the model and pricing kernels.
    #[must_use]
    pub fn model_costs(&self, rays: &[Ray]) -> Vec<f64> {
        let prepared: Vec<PreparedRay> = rays.par_iter().map(PreparedRay::new).collect();
        let entered = Entered::trace(self, rays, &prepared);
        model_costs_of(self.tree.nodes(), &prepared, &entered, Costs::default())
    }

    /// The top tree's nodes, root first.
    #[must_use]
    pub fn nodes(&self) -> &[Node] {
        self.tree.nodes()
    }

    /// The instances, in leaf order.
    #[must_use]
    pub fn instances(&self) -> &[Instance] {
        &self.instances
    }

    /// `source_index()[i]`: the input position of `instances()[i]`.
    #[must_use]
    pub fn source_index(&self) -> &[u32] {
        self.tree.source_index()
    }

    /// The prototypes.
    #[must_use]
    pub fn prototypes(&self) -> &[BvhView<'a>] {
        &self.prototypes
    }
}

/// Every instance each training ray enters (its leaf's box met), with the
/// tests the prototype makes for it and whether it hits: the top level's
/// [`Leaves`].
struct Entered {
    /// Ray `r`'s entries are `entries[offsets[r]..offsets[r + 1]]`, by leaf
    /// position ascending: (position, tests).
    offsets: Vec<usize>,
    entries: Vec<(u32, u32)>,
    /// Ray `r`'s hit positions, ascending: `hits[hit_offsets[r]..]`.
    hit_offsets: Vec<usize>,
    hits: Vec<u32>,
    /// `range[n]`: the instance positions under node `n`.
    range: Vec<(u32, u32)>,
}

impl Entered {
    fn trace(top: &TopLevel<'_>, rays: &[Ray], prepared: &[PreparedRay]) -> Entered {
        let view = top.view();
        let per_chunk: Vec<Vec<Vec<(u32, u32, bool)>>> = rays
            .par_chunks(256)
            .zip(prepared.par_chunks(256))
            .map(|(rays, prepared)| {
                rays.iter()
                    .zip(prepared)
                    .map(|(ray, p)| entries(&view, ray, p))
                    .collect()
            })
            .collect();
        let mut entered = Entered {
            offsets: vec![0],
            entries: Vec::new(),
            hit_offsets: vec![0],
            hits: Vec::new(),
            range: top.tree.subtree_ranges(),
        };
        for ray in per_chunk.into_iter().flatten() {
            for (position, tests, hit) in ray {
                entered.entries.push((position, tests));
                if hit {
                    entered.hits.push(position);
                }
            }
            entered.offsets.push(entered.entries.len());
            entered.hit_offsets.push(entered.hits.len());
        }
        entered
    }

    /// Ray `ray`'s part of `items`, delimited by `offsets`.
    fn slice<'a, T>(offsets: &[usize], items: &'a [T], ray: u32) -> Option<&'a [T]> {
        let (a, b) = (offsets.get(ray as usize)?, offsets.get(ray as usize + 1)?);
        items.get(*a..*b)
    }
}

/// The instances `ray` enters in `top`, ascending by leaf position:
/// (position, its prototype's tests, whether it hits).
fn entries(top: &TopLevelView<'_>, ray: &Ray, prepared: &PreparedRay) -> Vec<(u32, u32, bool)> {
    let mut out = Vec::new();
    traverse_top(
        top,
        &mut prepared.clone(),
        &mut (),
        &mut LeftFirst,
        |position, instance, prototype| {
            let (hit, stats) = srdh_core::occluded_counted(prototype, &instance.object_ray(ray));
            out.push((position, (stats.nodes + stats.triangles) as u32, hit));
            Step::Continue
        },
    );
    out
}

impl Leaves for Entered {
    fn hits_subtree(&self, node: u32, ray: u32) -> bool {
        let (lo, hi) = self.range[node as usize];
        let hits = Entered::slice(&self.hit_offsets, &self.hits, ray).unwrap_or(&[]);
        let i = hits.partition_point(|&p| p < lo);
        i < hits.len() && hits[i] < hi
    }

    /// The prototype's box and triangle tests (a ray not recorded, of
    /// another ray slice, makes none).
    fn leaf_tests(&self, leaf: &Node, ray: u32) -> f64 {
        let entries = Entered::slice(&self.offsets, &self.entries, ray).unwrap_or(&[]);
        match entries.binary_search_by_key(&leaf.index, |&(position, _)| position) {
            Ok(i) => f64::from(entries[i].1),
            Err(_) => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::tests::scene;
    use srdh_core::instance::occluded_counted;
    use srdh_core::InstanceError;

    /// A few soups as prototypes, placed many times by rotations, scales
    /// and mirrors, and rays through them.
    fn placed(seed: u64, copies: usize) -> (Vec<Bvh>, Vec<[[f32; 4]; 3]>, Vec<Ray>) {
        let prototypes: Vec<Bvh> = (0..3)
            .map(|k| build_sah(&scene(seed + k, 60 + 40 * k as usize, 0).0, &SahConfig::default()).unwrap())
            .collect();
        let (_, rays) = scene(seed + 7, 0, 1500);
        let transforms = (0..copies)
            .map(|i| {
                let angle = i as f32 * 0.7;
                let (s, c) = angle.sin_cos();
                let scale = 0.2 + 0.05 * (i % 5) as f32;
                let mirror = if i % 3 == 0 { -1.0 } else { 1.0 };
                let at = [
                    (i % 4) as f32 * 3.0,
                    (i / 4 % 4) as f32 * 3.0,
                    (i / 16) as f32 * 3.0,
                ];
                [
                    [c * scale, -s * scale, 0.0, at[0]],
                    [s * scale, c * scale, 0.0, at[1]],
                    [0.0, 0.0, mirror * scale, at[2]],
                ]
            })
            .collect();
        (prototypes, transforms, rays)
    }

    #[test]
    fn the_model_prices_exactly_what_the_traversal_counts_and_training_does_not_cost_more() {
        let (prototypes, transforms, rays) = placed(3, 40);
        let views: Vec<BvhView<'_>> = prototypes.iter().map(Bvh::view).collect();
        let instances: Vec<Instance> = transforms
            .iter()
            .enumerate()
            .map(|(i, &m)| Instance::new(m, (i % 3) as u32).unwrap())
            .collect();
        let mut top = TopLevel::build(&views, &instances).unwrap();
        let total = |top: &TopLevel<'_>| -> u64 {
            rays.iter()
                .map(|r| occluded_counted(&top.view(), r).1.tests())
                .sum()
        };
        let answers = |top: &TopLevel<'_>| -> Vec<bool> {
            rays.iter()
                .map(|r| srdh_core::instance::occluded(&top.view(), r))
                .collect()
        };
        let (before, before_answers) = (total(&top), answers(&top));
        top.choose_kernels(&rays);
        let model = top.model_costs(&rays);
        for (ray, &cost) in rays.iter().zip(&model) {
            assert_eq!(
                cost,
                occluded_counted(&top.view(), ray).1.tests() as f64,
                "{ray:?}"
            );
        }
        let after = total(&top);
        assert!(after <= before, "{after} > {before}");
        assert_eq!(answers(&top), before_answers);
        assert!(
            before_answers.iter().any(|&a| a) && !before_answers.iter().all(|&a| a),
            "the rays both hit and miss"
        );
        // Some node took a kernel other than the default.
        assert!(top
            .nodes()
            .iter()
            .any(|n| !n.is_leaf() && n.kernel() != Kernel::FrontToBack));
    }

    #[test]
    fn a_bad_instance_is_named_in_input_order() {
        let (prototypes, transforms, _) = placed(5, 6);
        let views: Vec<BvhView<'_>> = prototypes.iter().map(Bvh::view).collect();
        let mut instances: Vec<Instance> = transforms.iter().map(|&m| Instance::new(m, 0).unwrap()).collect();
        instances[4] = Instance::new(transforms[4], 9).unwrap();
        let err = TopLevel::build(&views, &instances).unwrap_err();
        assert!(
            matches!(
                err,
                InstancesError::Invalid(TopLevelError::Instance {
                    instance: 4,
                    error: InstanceError::NoSuchPrototype { prototype: 9, .. }
                })
            ),
            "{err}"
        );
        assert_eq!(
            err.to_string(),
            "instance 4: prototype 9 does not exist (3 given)"
        );
        // And none at all is an empty top level.
        let empty = TopLevel::build(&views, &[]).unwrap();
        assert!(empty.view().is_empty());
        assert!(!srdh_core::instance::occluded(
            &empty.view(),
            &Ray::new([0.0; 3], [1.0; 3], 0.0, 1.0)
        ));
    }
}

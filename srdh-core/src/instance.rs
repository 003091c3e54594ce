//! Instances: baked trees (prototypes) placed in the world by affine
//! transforms, under a top-level tree of their own, so that props that move
//! can sit beside a baked level without baking it again.
//!
//! - An [`Instance`] is a 3×4 world-from-object transform, its inverse and
//!   the index of its prototype (a [`BvhView`], typically a mapped blob).
//! - A [`TopLevelView`] borrows the top tree (the same [`Node`]s as a
//!   prototype's, each leaf holding one instance and boxed by exactly its
//!   [`Instance::world_bounds`]), the instances and the prototypes, and
//!   checks all of them once.
//! - [`occluded`] walks the top tree under its nodes' own kernels; at a leaf
//!   it maps the ray into the instance's object space
//!   ([`Instance::object_ray`]) and asks the prototype's any-hit
//!   [`crate::occluded`].
//!
//! An instance occludes a ray when the ray meets its world bounds and the
//! prototype occludes the object-space ray: [`occluded_reference`] is that
//! definition, by brute force. The world bounds are padded, so their cull
//! agrees with the object-space test except within rounding.
//!
//! Nothing here allocates or panics; the top level is rebuilt from its
//! instances (srdh-build's `instances` module) rather than stored in a blob.
//!
//! ```
//! use srdh_core::instance::occluded;
//! use srdh_core::{BvhView, Instance, Node, Ray, TopLevelView, Triangle};
//! // The prototype: one triangle in the plane z = 0.
//! let triangles = [Triangle::new([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])];
//! let nodes = [Node::leaf([0.0; 3], [1.0, 1.0, 0.0], 0, 1)];
//! let prototypes = [BvhView::new(&nodes, &triangles).unwrap()];
//! // Placed twice as large, 5 up the z axis.
//! let placed = [[2.0, 0.0, 0.0, 0.0], [0.0, 2.0, 0.0, 0.0], [0.0, 0.0, 2.0, 5.0]];
//! let instances = [Instance::new(placed, 0).unwrap()];
//! let (min, max) = instances[0].world_bounds(&prototypes).unwrap();
//! let top_nodes = [Node::leaf(min, max, 0, 1)];
//! let top = TopLevelView::new(&top_nodes, &instances, &prototypes).unwrap();
//! // (1.5, 0.25) is outside the prototype's triangle but inside its image.
//! assert!(occluded(&top, &Ray::new([1.5, 0.25, 0.0], [0.0, 0.0, 10.0], 0.0, 1.0)));
//! assert!(!occluded(&top, &Ray::new([2.5, 0.25, 0.0], [0.0, 0.0, 10.0], 0.0, 1.0)));
//! ```

use crate::geometry::PreparedRay;
use crate::view::validate_structure;
use crate::visit::{traverse_top, KernelOrder, Step};
use crate::{BvhView, Node, Ray, TraversalStats, TreeError};
use bytemuck::{Pod, Zeroable};
use core::fmt;
use glam::{Affine3A, DMat3, DVec3};

/// Largest condition number `‖L‖∞·‖L⁻¹‖∞` of an instance's linear part `L`:
/// beyond 2²⁴ the direction it squashes most is below `f32`'s precision
/// relative to the others, and object-space rays lose it to rounding.
pub const MAX_CONDITION: f64 = 16_777_216.0;

/// Relative padding of [`Instance::world_bounds`]: more than rounding to
/// `f32` (2⁻²⁴) takes away, with room for the rounding of a ray's transform.
const WORLD_BOUNDS_MARGIN: f64 = 1.0 / 1_048_576.0;

/// A prototype placed in the world: 100 bytes, `#[repr(C)]`, `Pod`.
///
/// | bytes   | field               | meaning |
/// |---------|---------------------|---------|
/// | 0..48   | `world_from_object` | 3×4 row-major affine map `p_world = L·p_object + t`: row `i` is `[L[i][0], L[i][1], L[i][2], t[i]]` |
/// | 48..96  | `object_from_world` | its inverse, in the same layout |
/// | 96..100 | `prototype`         | index into the top level's prototype slice |
///
/// [`Instance::new`] computes the inverse (in `f64`, rounded to `f32`) and
/// refuses a transform that is not finite or is singular or nearly so
/// ([`MAX_CONDITION`]); [`TopLevelView::new`] checks the stored inverse is
/// the one `new` computes, so bytes from anywhere are safe to trace.
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Instance {
    world_from_object: [[f32; 4]; 3],
    object_from_world: [[f32; 4]; 3],
    prototype: u32,
}

const _: () = assert!(core::mem::size_of::<Instance>() == 100);
const _: () = assert!(core::mem::align_of::<Instance>() == 4);

/// Why an instance cannot be traced.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum InstanceError {
    /// An entry of the world-from-object transform is NaN or infinite.
    NonFinite {
        /// Its row (0..3).
        row: u8,
        /// Its column (0..4; 3 is the translation).
        column: u8,
    },
    /// The linear part is singular, or so nearly that `f32` cannot undo it:
    /// its condition number exceeds [`MAX_CONDITION`].
    Singular {
        /// `‖L‖∞·‖L⁻¹‖∞`, infinite for a zero determinant.
        condition: f64,
    },
    /// The inverse has an entry beyond `f32`'s range.
    InverseOverflow,
    /// The stored object-from-world transform is not the inverse
    /// [`Instance::new`] computes from the world-from-object one.
    InverseMismatch,
    /// The prototype index is past the prototype slice.
    NoSuchPrototype {
        /// The index.
        prototype: u32,
        /// Prototypes given.
        prototypes: usize,
    },
    /// The prototype holds no triangles: it has no bounds to place.
    EmptyPrototype {
        /// The index.
        prototype: u32,
    },
    /// The prototype's box, placed in the world, lies beyond `f32`'s range.
    BoundsOverflow,
}

impl fmt::Display for InstanceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            InstanceError::NonFinite { row, column } => {
                write!(f, "transform entry (row {row}, column {column}) is not finite")
            }
            InstanceError::Singular { condition } => write!(
                f,
                "the transform is singular or nearly so (condition number {condition:e}, limit {MAX_CONDITION:e})"
            ),
            InstanceError::InverseOverflow => f.write_str("the inverse transform overflows f32"),
            InstanceError::InverseMismatch => {
                f.write_str("the stored inverse is not the inverse of the transform")
            }
            InstanceError::NoSuchPrototype { prototype, prototypes } => {
                write!(f, "prototype {prototype} does not exist ({prototypes} given)")
            }
            InstanceError::EmptyPrototype { prototype } => {
                write!(f, "prototype {prototype} holds no triangles")
            }
            InstanceError::BoundsOverflow => f.write_str("the placed prototype's box overflows f32"),
        }
    }
}

impl core::error::Error for InstanceError {}

/// `‖m‖∞`: the largest absolute row sum.
fn norm_inf(m: &DMat3) -> f64 {
    m.transpose()
        .to_cols_array_2d()
        .iter()
        .map(|row| DVec3::from_array(*row).abs().element_sum())
        .fold(0.0, f64::max)
}

/// The bits of a transform, for comparing two exactly (`-0.0` apart from `0.0`).
fn bits(m: &[[f32; 4]; 3]) -> [[u32; 4]; 3] {
    m.map(|row| row.map(f32::to_bits))
}

impl Instance {
    /// Place prototype `prototype` by `world_from_object` (3×4 row-major,
    /// see the type docs), computing the inverse.
    ///
    /// # Errors
    /// [`InstanceError::NonFinite`] naming the first non-finite entry,
    /// [`InstanceError::Singular`] for a condition number above
    /// [`MAX_CONDITION`] (a zero determinant included), and
    /// [`InstanceError::InverseOverflow`] when the inverse leaves `f32`'s
    /// range. Mirror transforms (negative determinant) are fine.
    pub fn new(world_from_object: [[f32; 4]; 3], prototype: u32) -> Result<Instance, InstanceError> {
        for (row, entries) in world_from_object.iter().enumerate() {
            if let Some(column) = entries.iter().position(|x| !x.is_finite()) {
                return Err(InstanceError::NonFinite {
                    row: row as u8,
                    column: column as u8,
                });
            }
        }
        let rows = world_from_object.map(|[a, b, c, t]| [a, b, c, t].map(f64::from));
        let linear = DMat3::from_cols_array_2d(&rows.map(|[a, b, c, _]| [a, b, c])).transpose();
        let determinant = linear.determinant();
        if determinant == 0.0 || !determinant.is_finite() {
            return Err(InstanceError::Singular {
                condition: f64::INFINITY,
            });
        }
        let inverse = linear.inverse();
        let condition = norm_inf(&linear) * norm_inf(&inverse);
        // A NaN condition is refused too.
        if condition.is_nan() || condition > MAX_CONDITION {
            return Err(InstanceError::Singular { condition });
        }
        let translation = -(inverse * DVec3::from_array(rows.map(|row| row[3])));
        let inverse_rows = inverse.transpose().to_cols_array_2d();
        let mut object_from_world = [[0.0f32; 4]; 3];
        for ((out, row), t) in object_from_world
            .iter_mut()
            .zip(inverse_rows)
            .zip(translation.to_array())
        {
            *out = [row[0] as f32, row[1] as f32, row[2] as f32, t as f32];
        }
        if !object_from_world.iter().flatten().all(|x| x.is_finite()) {
            return Err(InstanceError::InverseOverflow);
        }
        Ok(Instance {
            world_from_object,
            object_from_world,
            prototype,
        })
    }

    /// [`Instance::new`] from a glam affine transform (a `Mat4` converts
    /// with `Affine3A::from_mat4`): its rows, the linear part's beside the
    /// translation.
    ///
    /// # Errors
    /// As [`Instance::new`].
    pub fn from_affine(world_from_object: Affine3A, prototype: u32) -> Result<Instance, InstanceError> {
        let [x, y, z, t] = world_from_object.to_cols_array_2d();
        Instance::new(core::array::from_fn(|r| [x[r], y[r], z[r], t[r]]), prototype)
    }

    /// The world-from-object transform, 3×4 row-major.
    #[inline]
    #[must_use]
    pub const fn world_from_object(&self) -> &[[f32; 4]; 3] {
        &self.world_from_object
    }

    /// The object-from-world transform, 3×4 row-major.
    #[inline]
    #[must_use]
    pub const fn object_from_world(&self) -> &[[f32; 4]; 3] {
        &self.object_from_world
    }

    /// The prototype's index.
    #[inline]
    #[must_use]
    pub const fn prototype(&self) -> u32 {
        self.prototype
    }

    /// `ray` in the instance's object space: the origin through the whole
    /// object-from-world map, the direction through its linear part only,
    /// and `tmin`, `tmax` unchanged.
    ///
    /// An affine map `A` sends the world point `o + t·d` to
    /// `A(o) + t·L⁻¹d`: the same `t` names the same point in both spaces,
    /// so the segment and the parameter of any hit carry over. The object
    /// direction is not normalised, nor need it be. Each coordinate is
    /// `((m₀·x + m₁·y) + m₂·z) + m₃` in `f32`; a ray whose image overflows
    /// is degenerate in object space and not occluded there.
    #[inline]
    #[must_use]
    pub fn object_ray(&self, ray: &Ray) -> Ray {
        let [r0, r1, r2] = &self.object_from_world;
        let linear = |r: &[f32; 4], [x, y, z]: [f32; 3]| r[0] * x + r[1] * y + r[2] * z;
        let (o, d) = (ray.origin, ray.dir);
        Ray::new(
            [
                linear(r0, o) + r0[3],
                linear(r1, o) + r1[3],
                linear(r2, o) + r2[3],
            ],
            [linear(r0, d), linear(r1, d), linear(r2, d)],
            ray.tmin,
            ray.tmax,
        )
    }

    /// The box, in the world, of the prototype's root box placed by this
    /// instance: the exact image's bounds (computed in `f64` from the box's
    /// centre and half extent), widened by 2⁻²⁰ of their magnitude and
    /// rounded to `f32`. A top-level leaf holding this instance has exactly
    /// this box.
    ///
    /// # Errors
    /// [`InstanceError::NoSuchPrototype`] or
    /// [`InstanceError::EmptyPrototype`] when `prototypes` has no tree for
    /// this instance, [`InstanceError::BoundsOverflow`] when the box leaves
    /// `f32`'s range.
    pub fn world_bounds(&self, prototypes: &[BvhView<'_>]) -> Result<([f32; 3], [f32; 3]), InstanceError> {
        let prototype = prototypes
            .get(self.prototype as usize)
            .ok_or(InstanceError::NoSuchPrototype {
                prototype: self.prototype,
                prototypes: prototypes.len(),
            })?;
        let root = prototype.nodes().first().ok_or(InstanceError::EmptyPrototype {
            prototype: self.prototype,
        })?;
        let (lo, hi) = (
            DVec3::from_array(root.min.map(f64::from)),
            DVec3::from_array(root.max.map(f64::from)),
        );
        let (centre, half) = ((lo + hi) * 0.5, (hi - lo) * 0.5);
        let (mut min, mut max) = ([0.0f32; 3], [0.0f32; 3]);
        for (axis, row) in self.world_from_object.iter().enumerate() {
            let linear = DVec3::new(f64::from(row[0]), f64::from(row[1]), f64::from(row[2]));
            let c = linear.dot(centre) + f64::from(row[3]);
            let h = linear.abs().dot(half);
            // The smallest normal `f32` keeps a box at the origin from
            // collapsing to a point.
            let margin = (c.max(-c) + h) * WORLD_BOUNDS_MARGIN + f64::from(f32::MIN_POSITIVE);
            let (a, b) = ((c - h - margin) as f32, (c + h + margin) as f32);
            if !(a.is_finite() && b.is_finite()) {
                return Err(InstanceError::BoundsOverflow);
            }
            (min[axis], max[axis]) = (a, b);
        }
        Ok((min, max))
    }

    /// Everything [`TopLevelView::new`] checks of one instance: that
    /// [`Instance::new`] accepts its transform and gives its stored inverse
    /// bit for bit, and its [`Instance::world_bounds`] (which are returned).
    ///
    /// # Errors
    /// The first check that fails.
    pub fn check(&self, prototypes: &[BvhView<'_>]) -> Result<([f32; 3], [f32; 3]), InstanceError> {
        let recomputed = Instance::new(self.world_from_object, self.prototype)?;
        if bits(&recomputed.object_from_world) != bits(&self.object_from_world) {
            return Err(InstanceError::InverseMismatch);
        }
        self.world_bounds(prototypes)
    }
}

/// Why arrays do not make a [`TopLevelView`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum TopLevelError {
    /// The top tree breaks a tree invariant. Its leaves hold instances, so
    /// the error's "triangles" are instances.
    Tree(TreeError),
    /// An instance is invalid.
    Instance {
        /// The instance (its index in the instance slice).
        instance: u32,
        /// What is wrong with it.
        error: InstanceError,
    },
    /// A top-level leaf holds more than one instance.
    LeafNotOneInstance {
        /// The leaf.
        node: u32,
        /// Instances it holds.
        count: u32,
    },
    /// A top-level leaf's box is not its instance's
    /// [`Instance::world_bounds`].
    LeafNotInstanceBounds {
        /// The leaf.
        node: u32,
        /// Its instance.
        instance: u32,
    },
}

impl From<TreeError> for TopLevelError {
    fn from(e: TreeError) -> Self {
        TopLevelError::Tree(e)
    }
}

impl fmt::Display for TopLevelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TopLevelError::Tree(e) => write!(f, "top-level tree (whose triangles are instances): {e}"),
            TopLevelError::Instance { instance, error } => write!(f, "instance {instance}: {error}"),
            TopLevelError::LeafNotOneInstance { node, count } => {
                write!(f, "top-level leaf {node} holds {count} instances, not one")
            }
            TopLevelError::LeafNotInstanceBounds { node, instance } => write!(
                f,
                "top-level leaf {node}'s box is not the world bounds of its instance {instance}"
            ),
        }
    }
}

impl core::error::Error for TopLevelError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            TopLevelError::Tree(e) => Some(e),
            TopLevelError::Instance { error, .. } => Some(error),
            _ => None,
        }
    }
}

/// A top level ready to trace: the top tree, the instances in its leaf
/// order and the prototypes they place, all borrowed, their invariants
/// checked.
///
/// [`TopLevelView::new`] proves: the nodes form one tree in pair preorder
/// of depth at most [`MAX_DEPTH`](crate::MAX_DEPTH) with finite nested
/// boxes (the checks of [`BvhView::new`]), each leaf holds one instance,
/// the leaves cover the instances once in order, each leaf's box is its
/// instance's [`Instance::world_bounds`], and every instance passes
/// [`Instance::check`]. Inner nodes carry their kernels as a prototype's
/// do: the top level's own child orders.
#[derive(Clone, Copy, Debug)]
pub struct TopLevelView<'a> {
    nodes: &'a [Node],
    instances: &'a [Instance],
    prototypes: &'a [BvhView<'a>],
    depth: u32,
}

impl<'a> TopLevelView<'a> {
    /// Check `nodes`, `instances` and `prototypes` and make a view.
    ///
    /// Runs in `O(nodes + instances)` time with no allocation (the
    /// prototypes were checked when their views were made).
    ///
    /// # Errors
    /// The first broken invariant, as a [`TopLevelError`].
    pub fn new(
        nodes: &'a [Node],
        instances: &'a [Instance],
        prototypes: &'a [BvhView<'a>],
    ) -> Result<TopLevelView<'a>, TopLevelError> {
        let depth = validate_structure(nodes, instances.len(), |node_index, node, range| {
            if range.len() != 1 {
                return Err(TopLevelError::LeafNotOneInstance {
                    node: node_index,
                    count: range.len() as u32,
                });
            }
            let instance = range.start;
            let (min, max) = instances[instance as usize]
                .check(prototypes)
                .map_err(|error| TopLevelError::Instance { instance, error })?;
            if node.min != min || node.max != max {
                return Err(TopLevelError::LeafNotInstanceBounds {
                    node: node_index,
                    instance,
                });
            }
            Ok(())
        })?;
        Ok(TopLevelView {
            nodes,
            instances,
            prototypes,
            depth,
        })
    }

    /// Make a view without checking anything.
    ///
    /// # Safety
    /// The arrays must satisfy every invariant [`TopLevelView::new`]
    /// checks, and `depth` must be the tree's depth: traversal may index
    /// without bounds checks. Arrays that `TopLevelView::new` accepted
    /// once, unchanged since, qualify.
    #[must_use]
    pub const unsafe fn new_unchecked(
        nodes: &'a [Node],
        instances: &'a [Instance],
        prototypes: &'a [BvhView<'a>],
        depth: u32,
    ) -> TopLevelView<'a> {
        TopLevelView {
            nodes,
            instances,
            prototypes,
            depth,
        }
    }

    /// The top tree's nodes, root first.
    #[inline]
    #[must_use]
    pub const fn nodes(&self) -> &'a [Node] {
        self.nodes
    }

    /// The instances, in leaf order.
    #[inline]
    #[must_use]
    pub const fn instances(&self) -> &'a [Instance] {
        self.instances
    }

    /// The prototypes the instances place.
    #[inline]
    #[must_use]
    pub const fn prototypes(&self) -> &'a [BvhView<'a>] {
        self.prototypes
    }

    /// Levels of the top tree: 0 when empty, 1 for a lone instance.
    #[inline]
    #[must_use]
    pub const fn depth(&self) -> u32 {
        self.depth
    }

    /// Whether the top level holds no instances.
    #[inline]
    #[must_use]
    pub const fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
}

/// What a counted top-level traversal did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TopLevelStats {
    /// Top-level nodes visited (ray/box tests).
    pub nodes: u64,
    /// Instances entered: rays mapped into object space and traced.
    pub instances: u64,
    /// The prototypes' binary traversals, summed
    /// ([`crate::occluded_counted`]).
    pub prototype: TraversalStats,
}

impl TopLevelStats {
    /// Box plus triangle tests over both levels: the SRDH paper's cost
    /// measure, with every test costing 1.
    #[inline]
    #[must_use]
    pub const fn tests(&self) -> u64 {
        self.nodes + self.prototype.nodes + self.prototype.triangles
    }
}

/// Whether anything in `top` blocks `ray` (any hit in `[tmin, tmax]`).
///
/// Each inner top-level node's kernel decides which child is visited
/// first; each instance reached is traced by [`crate::occluded`] on
/// [`Instance::object_ray`]. The answer is [`occluded_reference`]'s. A
/// degenerate ray is never occluded. No allocation, no panic.
#[inline]
#[must_use]
pub fn occluded(top: &TopLevelView<'_>, ray: &Ray) -> bool {
    let mut prepared = PreparedRay::new(ray);
    traverse_top(
        top,
        &mut prepared,
        &mut (),
        &mut KernelOrder,
        |_, instance, prototype| Step::stop_if(crate::occluded(prototype, &instance.object_ray(ray))),
    )
}

/// [`occluded`], counted: top-level nodes visited, instances entered, and
/// the prototypes' binary traversals ([`crate::occluded_counted`], the cost
/// measure the kernels are chosen by). The answer is [`occluded`]'s.
#[must_use]
pub fn occluded_counted(top: &TopLevelView<'_>, ray: &Ray) -> (bool, TopLevelStats) {
    let mut stats = TopLevelStats::default();
    let mut top_nodes = TraversalStats::default();
    let (instances, prototype) = (&mut stats.instances, &mut stats.prototype);
    let mut prepared = PreparedRay::new(ray);
    let hit = traverse_top(
        top,
        &mut prepared,
        &mut top_nodes,
        &mut KernelOrder,
        |_, instance, view| {
            *instances += 1;
            let (hit, counted) = crate::occluded_counted(view, &instance.object_ray(ray));
            *prototype += counted;
            Step::stop_if(hit)
        },
    );
    stats.nodes = top_nodes.nodes;
    (hit, stats)
}

/// The definition [`occluded`] is tested against, with no tree at all:
/// some instance whose [`Instance::world_bounds`] the ray meets has a
/// prototype triangle that [`Instance::object_ray`] hits, every triangle
/// tested.
#[must_use]
pub fn occluded_reference(top: &TopLevelView<'_>, ray: &Ray) -> bool {
    let prepared = PreparedRay::new(ray);
    prepared.is_traceable()
        && top.instances.iter().any(|instance| {
            let Ok((min, max)) = instance.world_bounds(top.prototypes) else {
                return false;
            };
            let Some(prototype) = top.prototypes.get(instance.prototype as usize) else {
                return false;
            };
            prepared.hits_box(&min, &max)
                && crate::occluded_brute_force(prototype.triangles(), &instance.object_ray(ray))
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Triangle;

    const IDENTITY: [[f32; 4]; 3] = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]];

    #[test]
    fn the_inverse_undoes_the_transform() {
        // A quarter turn about z, scaled by 2 on one axis, mirrored and
        // scaled by 4 on z, moved: every entry of the inverse is exact.
        let m = [[0.0, -2.0, 0.0, 1.0], [1.0, 0.0, 0.0, 2.0], [0.0, 0.0, -4.0, 3.0]];
        let instance = Instance::new(m, 7).unwrap();
        assert_eq!(instance.prototype(), 7);
        assert_eq!(
            instance.object_from_world(),
            &[
                [0.0, 1.0, 0.0, -2.0],
                [-0.5, 0.0, 0.0, 0.5],
                [0.0, 0.0, -0.25, 0.75]
            ]
        );
        // The world point (1, 2, 3) + t·(4, 0, 6) is the object point
        // (0, 0, 0) + t·(0, −2, −1.5) for every t.
        let ray = instance.object_ray(&Ray::new([1.0, 2.0, 3.0], [4.0, 0.0, 6.0], 0.25, 0.5));
        assert_eq!(ray, Ray::new([0.0, 0.0, 0.0], [0.0, -2.0, -1.5], 0.25, 0.5));
        assert_eq!(
            instance.check(&[]),
            Err(InstanceError::NoSuchPrototype {
                prototype: 7,
                prototypes: 0
            })
        );
    }

    #[test]
    fn degenerate_transforms_are_refused() {
        let mut m = IDENTITY;
        m[1][3] = f32::NAN;
        assert_eq!(
            Instance::new(m, 0),
            Err(InstanceError::NonFinite { row: 1, column: 3 })
        );
        m[1][3] = 0.0;
        m[2][0] = f32::INFINITY;
        assert_eq!(
            Instance::new(m, 0),
            Err(InstanceError::NonFinite { row: 2, column: 0 })
        );
        // Rank 2: the third row is the sum of the others.
        let flat = [[1.0, 2.0, 3.0, 0.0], [4.0, 5.0, 6.0, 0.0], [5.0, 7.0, 9.0, 0.0]];
        assert!(matches!(
            Instance::new(flat, 0),
            Err(InstanceError::Singular { .. })
        ));
        // A zero scale, and one too thin for f32 to undo.
        for z in [0.0, 1e-8] {
            let mut m = IDENTITY;
            m[2][2] = z;
            assert!(
                matches!(Instance::new(m, 0), Err(InstanceError::Singular { .. })),
                "{z}"
            );
        }
        // Thin but resolvable, and uniformly tiny: fine (the condition
        // number does not see a uniform scale).
        let mut m = IDENTITY;
        m[2][2] = 1e-6;
        assert!(Instance::new(m, 0).is_ok());
        let tiny = IDENTITY.map(|row| row.map(|x| x * 1e-30));
        assert!(Instance::new(tiny, 0).is_ok());
        // A uniform scale whose inverse leaves f32's range.
        let tinier = IDENTITY.map(|row| row.map(|x| x * 1e-39));
        assert_eq!(Instance::new(tinier, 0), Err(InstanceError::InverseOverflow));
    }

    fn unit_prototype<'a>(nodes: &'a [Node; 1], triangles: &'a [Triangle; 1]) -> BvhView<'a> {
        BvhView::new(nodes, triangles).unwrap()
    }

    #[test]
    fn a_tampered_instance_is_refused() {
        let triangles = [Triangle::new([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])];
        let nodes = [Node::leaf([0.0; 3], [1.0, 1.0, 0.0], 0, 1)];
        let prototypes = [unit_prototype(&nodes, &triangles)];
        let good = Instance::new(IDENTITY, 0).unwrap();
        let (min, max) = good.check(&prototypes).unwrap();
        let top = [Node::leaf(min, max, 0, 1)];
        let mut words: [u32; 25] = bytemuck::cast(good);
        // The inverse's first entry, then the prototype index.
        words[12] = 2.0f32.to_bits();
        let tampered: [Instance; 1] = [bytemuck::cast(words)];
        assert_eq!(
            TopLevelView::new(&top, &tampered, &prototypes).map(|_| ()),
            Err(TopLevelError::Instance {
                instance: 0,
                error: InstanceError::InverseMismatch
            })
        );
        let mut words: [u32; 25] = bytemuck::cast(good);
        words[24] = 1;
        let tampered: [Instance; 1] = [bytemuck::cast(words)];
        assert_eq!(
            TopLevelView::new(&top, &tampered, &prototypes).map(|_| ()),
            Err(TopLevelError::Instance {
                instance: 0,
                error: InstanceError::NoSuchPrototype {
                    prototype: 1,
                    prototypes: 1
                }
            })
        );
        let empty = [BvhView::new(&[], &[]).unwrap()];
        assert_eq!(
            TopLevelView::new(&top, &[good], &empty).map(|_| ()),
            Err(TopLevelError::Instance {
                instance: 0,
                error: InstanceError::EmptyPrototype { prototype: 0 }
            })
        );
        let far = Instance::new(
            [
                [1e38, 0.0, 0.0, 3e38],
                [0.0, 1e38, 0.0, 0.0],
                [0.0, 0.0, 1e38, 0.0],
            ],
            0,
        )
        .unwrap();
        assert_eq!(far.world_bounds(&prototypes), Err(InstanceError::BoundsOverflow));
    }

    #[test]
    fn the_top_tree_is_checked() {
        let triangles = [Triangle::new([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])];
        let nodes = [Node::leaf([0.0; 3], [1.0, 1.0, 0.0], 0, 1)];
        let prototypes = [unit_prototype(&nodes, &triangles)];
        let mut moved = IDENTITY;
        moved[0][3] = 5.0;
        let instances = [
            Instance::new(IDENTITY, 0).unwrap(),
            Instance::new(moved, 0).unwrap(),
        ];
        let a = instances[0].world_bounds(&prototypes).unwrap();
        let b = instances[1].world_bounds(&prototypes).unwrap();
        let both = (a.0, b.1);
        let good = [
            Node::inner(both.0, both.1, 1, crate::Axis::X, crate::Kernel::FrontToBack),
            Node::leaf(a.0, a.1, 0, 1),
            Node::leaf(b.0, b.1, 1, 1),
        ];
        let top = TopLevelView::new(&good, &instances, &prototypes).unwrap();
        assert_eq!(top.depth(), 2);
        // The prototype's box is padded, not just rounded: it strictly
        // contains [0, 1] × [0, 1] × [0, 0].
        assert!(a.0.iter().all(|&x| x < 0.0) && a.1[0] > 1.0 && a.1[2] > 0.0);
        let ray = Ray::new([5.25, 0.25, -1.0], [0.0, 0.0, 2.0], 0.0, 1.0);
        assert!(occluded(&top, &ray) && occluded_reference(&top, &ray));
        let (hit, stats) = occluded_counted(&top, &ray);
        assert!(hit);
        // The left leaf's box is missed: one instance entered, three nodes.
        assert_eq!((stats.nodes, stats.instances), (3, 1));
        let one_leaf = [Node::leaf(both.0, both.1, 0, 2)];
        assert_eq!(
            TopLevelView::new(&one_leaf, &instances, &prototypes).map(|_| ()),
            Err(TopLevelError::LeafNotOneInstance { node: 0, count: 2 })
        );
        let mut loose = good;
        loose[2].max[1] += 1.0;
        loose[0].max[1] += 1.0;
        assert_eq!(
            TopLevelView::new(&loose, &instances, &prototypes).map(|_| ()),
            Err(TopLevelError::LeafNotInstanceBounds { node: 2, instance: 1 })
        );
        assert_eq!(
            TopLevelView::new(&good[..1], &instances, &prototypes).map(|_| ()),
            Err(TopLevelError::Tree(TreeError::ChildOutOfRange {
                node: 0,
                index: 1
            }))
        );
        assert!(TopLevelView::new(&[], &[], &prototypes).unwrap().is_empty());
    }
}

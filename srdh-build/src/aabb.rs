//! The axis-aligned box every build step bounds with: below the tree, the
//! binning and the wide nodes, so that each of them can use it without
//! importing the others.

use glam::Vec3A;
use srdh_core::Triangle;

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub min: Vec3A,
    /// Upper corner.
    pub max: Vec3A,
}

impl Aabb {
    /// The empty box: the identity of [`Aabb::union`].
    pub const EMPTY: Aabb = Aabb {
        min: Vec3A::splat(f32::INFINITY),
        max: Vec3A::splat(f32::NEG_INFINITY),
    };

    /// The bounds of one triangle.
    #[inline]
    #[must_use]
    pub fn of_triangle(t: &Triangle) -> Aabb {
        Aabb {
            min: Vec3A::from_array(t.min()),
            max: Vec3A::from_array(t.max()),
        }
    }

    /// The smallest box holding both.
    #[inline]
    #[must_use]
    pub fn union(self, other: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// The smallest box holding `self` and `p`.
    #[inline]
    #[must_use]
    pub fn grow(self, p: Vec3A) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// Half the surface area (0 for an empty or flat-and-thin box); SAH only
    /// ever uses ratios of areas, so the factor 2 is dropped.
    #[inline]
    #[must_use]
    pub fn half_area(&self) -> f32 {
        let d = (self.max - self.min).max(Vec3A::ZERO);
        d.x * d.y + d.y * d.z + d.z * d.x
    }

    /// The centre.
    #[inline]
    #[must_use]
    pub fn center(&self) -> Vec3A {
        (self.min + self.max) * 0.5
    }
}

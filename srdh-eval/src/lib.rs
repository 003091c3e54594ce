//! # srdh-eval
//!
//! The research harness around `srdh-build`: what measures, compares and
//! studies bakes rather than makes them. The `srdh` command line uses it
//! (`srdh bench`, `stability`, `render`, `demo`, `trace`'s counts,
//! `--procedural`); a program that only bakes its scene depends on
//! `srdh-build` alone and compiles none of this.
//!
//! ## Which crate a module belongs to
//!
//! One rule: a module stays in `srdh-build` if `bake`, `bake_with_rays`,
//! `bake_auto`, `refit_tree`, loading a scene or mesh (or a bake's ray
//! file), or writing a blob needs it; otherwise it lives here. So what
//! auto and refit price their candidates with (cost per ray, fixed-order
//! pricing: `srdh_build::refit`) stays there, while the general counted and
//! timed traces of a ray set ([`eval`]) are here.
//!
//! - [`bench`](mod@bench): every method on one scene, trained on a pre-render and tested
//!   on a larger render (`srdh bench`).
//! - [`stability`], [`moves`], [`predict`]: the gain across training sets, in
//!   moved setups, and how well a bake's cost predicts its cost in use
//!   (`srdh stability`).
//! - [`compare`]: each way `srdh bake` offers, traced on one render
//!   (`srdh demo`).
//! - [`render`]: per-pixel shadows and costs (`srdh render`).
//! - [`eval`]: exact counts and wall-clock passes over a ray set
//!   (`srdh trace`), and [`parallel`], the batch trace on every core.
//! - [`procedural`]: cities of any size, generated in memory
//!   (`--procedural city:10M`).
//! - [`demo`]: the embedded demo scene, a furnished bedroom, generated in
//!   code (`srdh demo`).
#![warn(missing_docs)]

pub mod bench;
pub mod compare;
pub mod demo;
pub mod eval;
pub mod moves;
pub mod parallel;
pub mod predict;
pub mod procedural;
pub mod render;
pub mod stability;

//! A blob's provenance: how its tree was baked, as `key: value` lines
//! ([`srdh_core::BvhView::provenance`]), which `srdh info` prints one by
//! one. Every bake writes [`METHOD`], [`TRAINING`] and [`REASON`]; an auto
//! bake adds [`VALIDATION`] and one [`COSTS`] line per training resolution
//! it tried; `srdh bake` adds [`PRESET`]; each `srdh refit` appends a
//! [`REFIT`] line and keeps the rest.

use crate::config::{BakeConfig, Method};
use crate::report::{AutoReport, BakeTimes, Validation};

/// What was baked: the method and its kernels.
pub const METHOD: &str = "method";
/// How many training rays, from what: an N×N pre-render and its seed, or
/// given rays.
pub const TRAINING: &str = "training";
/// The rays an auto bake priced its candidates on.
pub const VALIDATION: &str = "validate";
/// One training resolution of an auto bake: each candidate's tests per
/// validation ray.
pub const COSTS: &str = "costs";
/// Why this tree: what was asked for, or what auto weighed.
pub const REASON: &str = "reason";
/// The `srdh bake --preset`, and the options given beside it.
pub const PRESET: &str = "preset";
/// One `srdh refit`: the rays, the candidate kept and its cost.
pub const REFIT: &str = "refit";

/// The lines of a provenance text, in order; a key may repeat.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Provenance {
    lines: Vec<(String, String)>,
}

impl Provenance {
    /// The lines of `text`; a line without `": "` is kept whole as a
    /// value with an empty key.
    #[must_use]
    pub fn parse(text: &str) -> Provenance {
        let lines = text
            .lines()
            .map(|line| match line.split_once(": ") {
                Some((key, value)) => (key.to_owned(), value.to_owned()),
                None => (String::new(), line.to_owned()),
            })
            .collect();
        Provenance { lines }
    }

    /// Append `key: value`. A line break in `value` would start a line of
    /// its own, so each becomes a space.
    pub fn push(&mut self, key: &str, value: impl AsRef<str>) {
        self.lines.push((key.to_owned(), one_line(value.as_ref())));
    }

    /// Replace the value of the first line of `key`, or append one.
    pub fn set(&mut self, key: &str, value: impl AsRef<str>) {
        let value = one_line(value.as_ref());
        match self.lines.iter_mut().find(|(k, _)| k == key) {
            Some(line) => line.1 = value,
            None => self.lines.push((key.to_owned(), value)),
        }
    }

    /// The value of the first line of `key`.
    #[must_use]
    pub fn get(&self, key: &str) -> Option<&str> {
        self.lines.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    /// Every value of `key`, in order.
    pub fn all<'a>(&'a self, key: &'a str) -> impl Iterator<Item = &'a str> + 'a {
        self.lines
            .iter()
            .filter(move |(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// The text a blob stores: one `key: value` line each.
    #[must_use]
    pub fn to_text(&self) -> String {
        let mut text = String::new();
        for (key, value) in &self.lines {
            if !key.is_empty() {
                text.push_str(key);
                text.push_str(": ");
            }
            text.push_str(value);
            text.push('\n');
        }
        text
    }
}

/// Where a bake's training rays came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Training {
    /// None: the SAH tree reads no rays.
    None,
    /// An N×N pre-render of the scene.
    PreRender {
        /// N.
        res: u32,
        /// The seed of its area-light samples.
        seed: u64,
    },
    /// Given by the caller.
    Given,
}

/// What a bake of `config` records, from its `times` (the ray counts),
/// auto's report where it ran, and where the training rays came from.
#[must_use]
pub fn of_bake(
    config: &BakeConfig,
    times: &BakeTimes,
    auto: Option<&AutoReport>,
    training: Training,
) -> String {
    let mut p = Provenance::default();
    let training_line = match training {
        Training::None => "none: the SAH tree reads no rays".to_owned(),
        Training::PreRender { res, seed } => format!(
            "{} rays of the {res}×{res} pre-render (seed {seed}), {} of them blocked by a triangle",
            times.train_rays, times.train_rays_occluded
        ),
        Training::Given => format!(
            "{} rays given, {} of them blocked by a triangle",
            times.train_rays, times.train_rays_occluded
        ),
    };
    match auto {
        None => {
            p.push(METHOD, describe(config));
            p.push(TRAINING, training_line);
            let mut reason = format!("asked for (method {}), not chosen by auto", config.method.name());
            if let Some(top) = &times.top_kept {
                if let Some((srdh, sah)) = top.against_sah_tree {
                    let per_ray = 1.0 / times.train_rays.max(1) as f64;
                    reason.push_str(&format!(
                        "; the SRDH tree cost the training rays {:.2} tests per ray and the SAH tree with kernels chosen from them {:.2}, so the stage kept the {}",
                        srdh * per_ray,
                        sah * per_ray,
                        if top.kept_sah_tree { "SAH tree (as ordered bakes it)" } else { "SRDH tree" }
                    ));
                }
            }
            p.push(REASON, reason);
        }
        Some(report) => {
            let kept = report.kept().candidate;
            p.push(
                METHOD,
                format!(
                    "{}, chosen by auto; {}",
                    kept.name(),
                    describe(&kept.as_bake(config))
                ),
            );
            let mut training_line = training_line;
            if report.validation == Validation::Split && kept.is_trained() {
                training_line.push_str(&format!(
                    "; auto chose the method from {} of them, then trained it on all",
                    report.levels[report.kept_level].train_rays
                ));
            }
            p.push(TRAINING, training_line);
            p.push(
                VALIDATION,
                match report.validation {
                    Validation::PreRender { res, seed } => format!(
                        "{} rays of the {res}×{res} pre-render (seed {seed}), which shares no pixel with a training pre-render",
                        report.validation_rays
                    ),
                    Validation::Given => format!("{} rays given", report.validation_rays),
                    Validation::Split => format!(
                        "{} of the given rays (ray i where splitmix64(i) is odd), the candidates trained on the other {}",
                        report.validation_rays, report.levels[0].train_rays
                    ),
                },
            );
            for level in &report.levels {
                let from = match level.train_res {
                    Some(res) => format!("{res}×{res}"),
                    None => "given".to_owned(),
                };
                let costs: Vec<String> = level
                    .candidates
                    .iter()
                    .map(|c| format!("{} {:.2}", c.candidate.name(), c.cost_per_ray))
                    .collect();
                p.push(
                    COSTS,
                    format!(
                        "{from} ({} training rays): {} tests per validation ray; kept {}",
                        level.train_rays,
                        costs.join(", "),
                        level.kept().candidate.name()
                    ),
                );
            }
            p.push(REASON, report.model_reason());
            if let Some(reason) = report.resolution_reason() {
                p.push(REASON, reason);
            }
        }
    }
    p.to_text()
}

/// What `config`'s method bakes, in a phrase.
fn describe(config: &BakeConfig) -> String {
    let kernels = config.srdh.kernels.name();
    match config.method {
        Method::Sah => format!(
            "sah: the SAH tree, every inner node {}",
            config.srdh.sah.kernel.name()
        ),
        Method::Ordered => format!(
            "ordered: the SAH tree, each node's kernel chosen from the training rays (kernels {kernels})"
        ),
        Method::Srdh => {
            format!("srdh: the SRDH tree and kernels fitted to the training rays (kernels {kernels})")
        }
        Method::Auto => format!("auto (kernels {kernels})"),
    }
}

/// `text` with every line break a space.
fn one_line(text: &str) -> String {
    text.replace(['\r', '\n'], " ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_round_trip_and_a_set_replaces_the_first() {
        let mut p = Provenance::default();
        p.push(METHOD, "srdh, kernels all");
        p.push(COSTS, "8×8: a");
        p.push(COSTS, "16×16: b");
        p.push(REASON, "two\nlines");
        let text = p.to_text();
        assert_eq!(
            text,
            "method: srdh, kernels all\ncosts: 8×8: a\ncosts: 16×16: b\nreason: two lines\n"
        );
        let parsed = Provenance::parse(&text);
        assert_eq!(parsed, p);
        assert_eq!(parsed.all(COSTS).collect::<Vec<_>>(), ["8×8: a", "16×16: b"]);
        let mut changed = parsed.clone();
        changed.set(COSTS, "32×32: c");
        changed.set(PRESET, "paper");
        assert_eq!(changed.all(COSTS).collect::<Vec<_>>(), ["32×32: c", "16×16: b"]);
        assert_eq!(changed.get(PRESET), Some("paper"));
        // A line without a key is kept.
        assert_eq!(Provenance::parse("free text\n").to_text(), "free text\n");
    }
}

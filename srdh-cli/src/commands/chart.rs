//! The SVG charts: `srdh bench --chart`, what each method costs to bake
//! against what it saves at trace time, and `srdh stability --chart`, how the
//! trained methods move between training sets.

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use srdh_eval::bench::BenchReport;
use srdh_eval::moves::MovesReport;
use srdh_eval::predict::{Fit, PredictionReport, PREDICT_METHODS};
use srdh_eval::stability::StabilityReport;
use std::path::Path;

/// A chart of `f64` against `f64`, drawn into an SVG string.
type SvgChart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// One method's line through `points`, each point marked by a circle of
/// `radius`, with its legend entry (none for a line another one names).
fn draw_method(
    chart: &mut SvgChart<'_, '_>,
    points: &[(f64, f64)],
    color: RGBColor,
    radius: i32,
    label: Option<String>,
) -> anyhow::Result<()> {
    let style = color.stroke_width(2);
    let line = chart.draw_series(LineSeries::new(points.iter().copied(), style))?;
    if let Some(label) = label {
        line.label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
    }
    chart.draw_series(points.iter().map(|&p| Circle::new(p, radius, color.filled())))?;
    Ok(())
}

/// The legend in the upper right, on a translucent white box.
fn draw_legend<'a, 'b: 'a>(chart: &mut SvgChart<'a, 'b>) -> anyhow::Result<()> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .draw()?;
    Ok(())
}

/// One point per method that makes a blob: preprocessing seconds (x) against
/// box + triangle tests per test ray (y), labelled with the measured Mrays/s.
/// The two methods that are not blobs (`sah-random`, a per-ray coin, and
/// `oracle-sah`, a lower bound) are drawn as horizontal lines.
pub fn write_chart(report: &BenchReport, path: &Path) -> anyhow::Result<()> {
    let blobs: Vec<_> = report.methods.iter().filter(|m| m.bytes.is_some()).collect();
    let x_max = blobs.iter().map(|m| m.build_s).fold(0.0, f64::max).max(1e-6) * 1.25;
    let y_max = report
        .methods
        .iter()
        .map(|m| m.cost_per_ray)
        .fold(0.0, f64::max)
        .max(1e-6)
        * 1.1;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let caption = format!(
            "{}: {} triangles, {} test rays, {:.1}% occluded",
            report.scene,
            report.triangles,
            report.test_rays,
            100.0 * report.occluded_fraction
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_desc("preprocessing from the loaded scene, seconds")
            .y_desc("box + triangle tests per test ray")
            .draw()?;
        for bound in report.methods.iter().filter(|m| m.bytes.is_none()) {
            let y = bound.cost_per_ray;
            let style = if bound.name == "oracle-sah" {
                GREEN.stroke_width(2)
            } else {
                MAGENTA.stroke_width(2)
            };
            chart
                .draw_series(LineSeries::new([(0.0, y), (x_max, y)], style))?
                .label(if bound.name == "oracle-sah" {
                    format!("oracle-sah: {y:.1}, lower bound for the SAH tree")
                } else {
                    format!("{}: {y:.1}, per-ray coin, no blob", bound.name)
                })
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
        }
        chart.draw_series(blobs.iter().map(|m| {
            let color = if m.name.starts_with("srdh") {
                RED
            } else if m.name.starts_with("ordered") {
                BLUE
            } else {
                BLACK
            };
            let label = match m.mrays_per_s {
                Some(v) => format!("{} {v:.2} Mrays/s", m.name),
                None => m.name.clone(),
            };
            // srdh-lr and srdh-all usually land close together: one label
            // above its point, the other below.
            let dy = if m.name == "srdh-lr" { 6 } else { -14 };
            EmptyElement::at((m.build_s, m.cost_per_ray))
                + Circle::new((0, 0), 5, color.filled())
                + Text::new(label, (8, dy), ("sans-serif", 13))
        }))?;
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.3))
            .draw()?;
        root.present()?;
    }
    super::write_text(path, &svg)
}

/// `srdh stability --chart`: each trained method's cost against the cheapest
/// fixed SAH order (y, percent) per training set, by the set's training rays
/// (x, logarithmic): how far a method moves between sets of about the same
/// size, and how it improves with more rays.
pub fn write_stability_chart(report: &StabilityReport, path: &Path) -> anyhow::Result<()> {
    // x is log2 of the training rays on a linear axis, labelled in rays: the
    // ticks then fall inside any range, even one short of a power of ten.
    let xs: Vec<f64> = report
        .training_sets
        .iter()
        .map(|s| (s.train_rays.max(1) as f64).log2())
        .collect();
    let (x_min, x_max) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    let x_pad = ((x_max - x_min) * 0.06).max(0.25);
    let (x_lo, x_hi) = (x_min - x_pad, x_max + x_pad);
    let values = report.methods.iter().flat_map(|m| &m.vs_best_percent).copied();
    let (y_min, y_max) = values
        .filter(|v| v.is_finite())
        .fold((0.0_f64, 0.0_f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let span = (y_max - y_min).max(1.0);
    // Headroom above the data for the legend.
    let (y_lo, y_hi) = (y_min - 0.06 * span, y_max + 0.4 * span);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let caption = format!(
            "{}: {} triangles, {} test rays; against {} ({:.2} tests per ray)",
            report.scene, report.triangles, report.test_rays, report.baseline, report.baseline_cost_per_ray
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 18))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_desc("training rays (one pre-render each; logarithmic)")
            .x_label_formatter(&|x| format!("{:.0}", x.exp2()))
            .y_desc("cost against the best fixed SAH order, %")
            .draw()?;
        chart.draw_series(LineSeries::new(
            [(x_lo, 0.0), (x_hi, 0.0)],
            BLACK.mix(0.4).stroke_width(1),
        ))?;
        let colors = [BLUE, RGBColor(230, 140, 0), RED];
        for (m, color) in report.methods.iter().zip(colors.iter().cycle()) {
            let points: Vec<(f64, f64)> = xs
                .iter()
                .copied()
                .zip(m.vs_best_percent.iter().copied())
                .collect();
            let label = format!(
                "{}: mean {:+.1}%, spread {:.1} points",
                m.name, m.mean_vs_best_percent, m.spread_points
            );
            draw_method(&mut chart, &points, *color, 4, Some(label))?;
        }
        draw_legend(&mut chart)?;
        root.present()?;
    }
    super::write_text(path, &svg)
}

/// `srdh stability --moves --chart`: each method's cost over the best fixed
/// SAH order's (y) per changed setup (x, in the suite's order), with lines
/// at 1.0 (as good as the best fixed order) and 1.02 (the target's bound).
pub fn write_moves_chart(report: &MovesReport, path: &Path) -> anyhow::Result<()> {
    let n = report.cases.len().max(1);
    let ratios = report
        .cases
        .iter()
        .flat_map(|c| c.methods.iter().map(|m| m.ratio));
    let (y_min, y_max) = ratios
        .filter(|v| v.is_finite())
        .fold((1.0_f64, 1.02_f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let span = (y_max - y_min).max(0.05);
    let (y_lo, y_hi) = (y_min - 0.05 * span, y_max + 0.35 * span);
    let (x_lo, x_hi) = (-0.5, n as f64 - 0.5);
    let names: Vec<String> = report.cases.iter().map(|c| c.case.clone()).collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1200, 620)).into_drawing_area();
        root.fill(&WHITE)?;
        let caption = format!(
            "{}: {} triangles; cost over the best fixed SAH order's, per changed setup",
            report.scene, report.triangles
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 18))
            .margin(16)
            .x_label_area_size(120)
            .y_label_area_size(64)
            .build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_labels(n)
            .x_label_style(
                ("sans-serif", 12)
                    .into_text_style(&root)
                    .transform(FontTransform::Rotate90),
            )
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 {
                    names.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc("cost per test ray / best fixed SAH order's")
            .draw()?;
        for (y, style) in [
            (1.0, BLACK.mix(0.5).stroke_width(1)),
            (1.02, RED.mix(0.5).stroke_width(1)),
        ] {
            chart
                .draw_series(LineSeries::new([(x_lo, y), (x_hi, y)], style))?
                .label(format!("{y:.2}"))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
        }
        // One colour per method: the array's length is checked against METHODS'.
        let colors: [RGBColor; srdh_eval::moves::METHODS.len()] = [
            BLACK,
            BLUE,
            RED,
            RGBColor(230, 140, 0),
            RGBColor(0, 150, 60),
            RGBColor(150, 60, 200),
            RGBColor(0, 160, 190),
        ];
        for (k, (name, color)) in srdh_eval::moves::METHODS.iter().zip(colors).enumerate() {
            let points: Vec<(f64, f64)> = report
                .cases
                .iter()
                .enumerate()
                .filter_map(|(i, c)| c.methods.get(k).map(|m| (i as f64, m.ratio)))
                .collect();
            draw_method(&mut chart, &points, color, 3, Some((*name).to_owned()))?;
        }
        draw_legend(&mut chart)?;
        root.present()?;
    }
    super::write_text(path, &svg)
}

/// `srdh stability --predict --chart`: each bake's cost on its test rays
/// (y) against its cost on its training rays (x), both logarithmic, with
/// the line measured = predicted. One colour per method; per scene and
/// method a line through the unchanged setup's points in training order
/// (smallest set first), and each moved setup's point as a ring; each
/// scene named at its srdh line's end.
pub fn write_prediction_chart(report: &PredictionReport, path: &Path) -> anyhow::Result<()> {
    // Logarithms on linear axes, labelled in tests per ray, as the stability
    // chart does.
    let log = |v: f64| v.max(1e-9).log2();
    let values = report
        .scenes
        .iter()
        .flat_map(|s| &s.points)
        .flat_map(|p| [log(p.predicted), log(p.measured)]);
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (0.0, 1.0) };
    let pad = ((hi - lo) * 0.05).max(0.1);
    // Headroom above for the legend.
    let (lo, hi, top) = (lo - pad, hi + pad, hi + pad + 0.35 * (hi - lo + 2.0 * pad));
    let fit_text = |fit: &Fit| {
        let r2 = fit
            .r_squared
            .map_or_else(|| "-".to_owned(), |v| format!("{v:.3}"));
        let worst = fit.worst.as_ref().map_or(0.0, |w| w.ratio);
        format!("R² {r2}, worst measured/predicted {worst:.2}")
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, 800)).into_drawing_area();
        root.fill(&WHITE)?;
        let names: Vec<&str> = report.scenes.iter().map(|s| s.scene.as_str()).collect();
        // Each scene is named on the chart; the caption lists few.
        let scenes = match names.join(", ") {
            listed if listed.chars().count() <= 40 => listed,
            _ => format!("{} scenes", names.len()),
        };
        let caption = format!(
            "Measured against predicted cost, {scenes}: {}",
            fit_text(&report.fit)
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 16))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(lo..hi, lo..top)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_desc("predicted: box + triangle tests per training ray (logarithmic)")
            .y_desc("measured: tests per test ray (logarithmic)")
            .x_label_formatter(&|x| format!("{:.1}", x.exp2()))
            .y_label_formatter(&|y| format!("{:.1}", y.exp2()))
            .draw()?;
        let diagonal = BLACK.mix(0.5).stroke_width(1);
        chart
            .draw_series(LineSeries::new([(lo, lo), (hi, hi)], diagonal))?
            .label("measured = predicted")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], diagonal));
        let colors: [RGBColor; PREDICT_METHODS.len()] = [BLACK, BLUE, RED, RGBColor(150, 60, 200)];
        for (k, (name, color)) in PREDICT_METHODS.iter().zip(colors).enumerate() {
            for (i, s) in report.scenes.iter().enumerate() {
                let of_method = || s.points.iter().filter(|p| p.method == *name);
                let unchanged: Vec<(f64, f64)> = of_method()
                    .filter(|p| p.setup == "unchanged")
                    .map(|p| (log(p.predicted), log(p.measured)))
                    .collect();
                let label = (i == 0).then(|| {
                    let fit = report
                        .methods
                        .get(k)
                        .map(|m| fit_text(&m.fit))
                        .unwrap_or_default();
                    format!("{name}: {fit}")
                });
                draw_method(&mut chart, &unchanged, color, 3, label)?;
                chart.draw_series(
                    of_method()
                        .filter(|p| p.setup != "unchanged")
                        .map(|p| Circle::new((log(p.predicted), log(p.measured)), 2, color.mix(0.5))),
                )?;
                if *name == "srdh" {
                    if let Some(&end) = unchanged.last() {
                        chart
                            .draw_series([EmptyElement::at(end)
                                + Text::new(s.scene.clone(), (6, -14), ("sans-serif", 13))])?;
                    }
                }
            }
        }
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label("line: the unchanged setup over the training sizes, the scene named at srdh's largest; ring: a moved setup")
            .legend(|(x, y)| Circle::new((x + 10, y), 2, BLACK.mix(0.5)));
        draw_legend(&mut chart)?;
        root.present()?;
    }
    super::write_text(path, &svg)
}

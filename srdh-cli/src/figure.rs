//! `srdh render`'s picture: the shadow image, one cost heatmap per tree on a
//! shared colour scale, and a difference panel per later tree against the
//! first, drawn into an RGB buffer and encoded as a PNG.
//!
//! Pixels are painted straight into the buffer (one render pixel is a square
//! of `scale`×`scale`); plotters' bitmap backend draws the frames and colour
//! bars over it, and the text is set with ab_glyph in a font the binary
//! embeds.

use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};
use anyhow::{bail, Context};
use plotters::prelude::*;
use srdh_eval::render::Render;

/// The text's typeface: Ubuntu Light, embedded by `epaint_default_fonts`
/// with its licence (Ubuntu Font Licence 1.0), so nothing is looked up at
/// run time.
fn font() -> anyhow::Result<FontRef<'static>> {
    FontRef::try_from_slice(epaint_default_fonts::UBUNTU_LIGHT).context("the embedded font cannot be read")
}

/// Where a line of text sits relative to its x.
#[derive(Clone, Copy)]
enum Align {
    Left,
    Centre,
    Right,
}

/// Text set into an RGB buffer.
struct Canvas<'a> {
    rgb: &'a mut [u8],
    width: u32,
    height: u32,
    font: FontRef<'static>,
}

impl Canvas<'_> {
    /// `text` in black, `size` pixels high, its top at `y`, aligned at `x`:
    /// each glyph at the caret plus its own bearing, kerned, coverage
    /// blended over what is there.
    fn text(&mut self, text: &str, size: f32, x: f32, y: f32, align: Align) {
        let font = self.font.as_scaled(PxScale::from(size));
        let mut width = 0.0;
        let mut prev = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                width += font.kern(p, id);
            }
            width += font.h_advance(id);
            prev = Some(id);
        }
        let mut caret = match align {
            Align::Left => x,
            Align::Centre => x - width / 2.0,
            Align::Right => x - width,
        };
        let baseline = y + font.ascent();
        let mut prev = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                caret += font.kern(p, id);
            }
            prev = Some(id);
            let glyph = id.with_scale_and_position(PxScale::from(size), point(caret, baseline));
            caret += font.h_advance(id);
            let Some(outline) = self.font.outline_glyph(glyph) else {
                continue;
            };
            let bounds = outline.px_bounds();
            let (w, h) = (self.width as i32, self.height as i32);
            let rgb = &mut *self.rgb;
            outline.draw(|gx, gy, coverage| {
                let (px, py) = (bounds.min.x as i32 + gx as i32, bounds.min.y as i32 + gy as i32);
                if (0..w).contains(&px) && (0..h).contains(&py) {
                    let at = ((py * w + px) * 3) as usize;
                    let keep = 1.0 - coverage.clamp(0.0, 1.0);
                    for c in &mut rgb[at..at + 3] {
                        *c = (f32::from(*c) * keep).round() as u8;
                    }
                }
            });
        }
    }
}

/// Side of one panel, at least: small renders are scaled up by whole pixels.
const MIN_PANEL: u32 = 256;
const GAP: u32 = 16;
const CAPTION_H: u32 = 34;
const TITLE_H: u32 = 44;
const BAR_H: u32 = 12;
const FOOT_H: u32 = 74;

/// Viridis (matplotlib's default map: perceptually even, readable in grey and
/// by most colour-blind readers), at nine even stops.
const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 44, 122],
    [59, 81, 139],
    [44, 113, 142],
    [33, 144, 141],
    [39, 173, 129],
    [92, 200, 99],
    [170, 220, 50],
    [253, 231, 37],
];

/// ColorBrewer's RdBu from blue (−1, saved) through white (0) to red (+1, paid).
const RED_BLUE: [[u8; 3]; 5] = [
    [33, 102, 172],
    [146, 197, 222],
    [247, 247, 247],
    [244, 165, 130],
    [178, 24, 43],
];

/// The shadow image: fully shadowed to fully lit.
const SHADOWED: [u8; 3] = [28, 28, 40];
const LIT: [u8; 3] = [250, 236, 196];

/// Linear interpolation along `stops`, spread evenly over `t` in [0, 1].
fn ramp(stops: &[[u8; 3]], t: f64) -> [u8; 3] {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (stops.len() - 1) as f64;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f64;
    let (a, b) = (stops[i], stops[i + 1]);
    [0, 1, 2].map(|c| (f64::from(a[c]) + f * (f64::from(b[c]) - f64::from(a[c]))).round() as u8)
}

/// The heatmap's colour of a pixel cost on a scale up to `max`.
#[must_use]
pub fn heat(cost: f64, max: f64) -> [u8; 3] {
    ramp(&VIRIDIS, cost / max)
}

/// The difference panel's colour of `delta` on a scale of ±`max`.
#[must_use]
pub fn diverging(delta: f64, max: f64) -> [u8; 3] {
    ramp(&RED_BLUE, 0.5 + 0.5 * delta / max)
}

/// Pixels no primary ray hits: a light checkerboard, "nothing here".
fn empty(x: u32, y: u32) -> [u8; 3] {
    if (x / 8 + y / 8) % 2 == 0 {
        [226, 226, 226]
    } else {
        [242, 242, 242]
    }
}

/// The value at fraction `q` of the sorted `values` (0 for none).
fn quantile(mut values: Vec<f64>, q: f64) -> f64 {
    values.sort_by(f64::total_cmp);
    match values.len() {
        0 => 0.0,
        n => values[((n - 1) as f64 * q).round() as usize],
    }
}

/// What the picture shows and says.
pub struct Figure<'a> {
    /// The numbers.
    pub render: &'a Render,
    /// One name per tree (the method, or the blob's file stem).
    pub labels: &'a [String],
    /// The line above the panels (scene, resolution, rays).
    pub caption: &'a str,
}

/// A panel's place and words.
struct Panel {
    x: u32,
    title: String,
    subtitle: String,
}

/// The layout, and the two colour scales, of a figure.
pub struct Layout {
    /// Image pixels per render pixel.
    pub scale: u32,
    /// Side of a panel in image pixels.
    pub side: u32,
    /// The whole image.
    pub width: u32,
    /// The whole image.
    pub height: u32,
    /// The heatmaps' top (a 99.5th percentile of hit pixels' costs, so that
    /// a few very dear pixels do not leave the rest in one colour).
    pub heat_max: f64,
    /// The difference panels' ± range (the 99th percentile of |B − A|).
    pub diff_max: f64,
}

impl Figure<'_> {
    /// Panels in order: shadows, one heatmap per tree, one difference per
    /// tree after the first.
    fn panels(&self) -> usize {
        let trees = self.render.trees.len();
        1 + trees + trees.saturating_sub(1)
    }

    /// Where everything goes.
    #[must_use]
    pub fn layout(&self) -> Layout {
        let r = self.render;
        let scale = MIN_PANEL.div_ceil(r.resolution.max(1)).max(1);
        let side = r.resolution * scale;
        let panels = self.panels() as u32;
        let hit: Vec<usize> = (0..r.lit.len()).filter(|&p| r.lit[p].is_some()).collect();
        let costs = r
            .trees
            .iter()
            .flat_map(|t| hit.iter().map(|&p| t.per_pixel[p] as f64))
            .collect();
        let diffs = r
            .trees
            .iter()
            .skip(1)
            .flat_map(|t| {
                hit.iter()
                    .map(|&p| (t.per_pixel[p] as f64 - r.trees[0].per_pixel[p] as f64).abs())
            })
            .collect();
        Layout {
            scale,
            side,
            width: GAP + panels * (side + GAP),
            height: CAPTION_H + TITLE_H + side + FOOT_H,
            heat_max: quantile(costs, 0.995).max(1.0),
            diff_max: quantile(diffs, 0.99).max(1.0),
        }
    }

    /// The picture as PNG bytes.
    ///
    /// # Errors
    /// One label per tree is needed; the font or the encoder may fail.
    pub fn png(&self) -> anyhow::Result<Vec<u8>> {
        let r = self.render;
        if self.labels.len() != r.trees.len() {
            bail!("{} labels for {} trees", self.labels.len(), r.trees.len());
        }
        let l = self.layout();
        let mut rgb = vec![255u8; (l.width * l.height * 3) as usize];
        let top = CAPTION_H + TITLE_H;
        let mut panels = Vec::new();
        // Panel i's left edge.
        let left = |i: usize| GAP + i as u32 * (l.side + GAP);
        let trees = r.trees.len();
        // The shadow image.
        let at = left(0);
        self.paint(&mut rgb, &l, at, top, |p| {
            r.lit[p].map(|f| ramp(&[SHADOWED, LIT], f64::from(f)))
        });
        panels.push(Panel {
            x: at,
            title: "shadows".to_owned(),
            subtitle: "share of the lights each pixel sees".to_owned(),
        });
        // The heatmaps.
        for (i, (tree, label)) in r.trees.iter().zip(self.labels).enumerate() {
            let at = left(1 + i);
            self.paint(&mut rgb, &l, at, top, |p| {
                r.lit[p].map(|_| heat(tree.per_pixel[p] as f64, l.heat_max))
            });
            let mut subtitle = format!("{:.1} tests per ray", tree.cost_per_ray());
            if i > 0 {
                subtitle.push_str(&format!(
                    ", {:+.1}% vs {}",
                    100.0 * (tree.cost_per_ray() / r.trees[0].cost_per_ray() - 1.0),
                    self.labels[0]
                ));
            }
            panels.push(Panel {
                x: at,
                title: label.clone(),
                subtitle,
            });
        }
        let heat_span = (left(1), left(1 + trees) - GAP);
        // The differences against the first tree.
        for (i, (tree, label)) in r.trees.iter().zip(self.labels).enumerate().skip(1) {
            let base = &r.trees[0];
            let at = left(trees + i);
            self.paint(&mut rgb, &l, at, top, |p| {
                r.lit[p].map(|_| diverging(tree.per_pixel[p] as f64 - base.per_pixel[p] as f64, l.diff_max))
            });
            panels.push(Panel {
                x: at,
                title: format!("{label} − {}", self.labels[0]),
                subtitle: "per pixel: blue saved, red paid".to_owned(),
            });
        }
        let bar_y = top + l.side + 12;
        let heat_labels = {
            // The top is a percentile: dearer pixels take its colour.
            let m = l.heat_max;
            [
                "0".to_owned(),
                format!("{:.0}", m / 2.0),
                format!("{m:.0} or more"),
            ]
        };
        let diff_labels = {
            let m = l.diff_max;
            [
                format!("−{m:.0} or less"),
                "0".to_owned(),
                format!("+{m:.0} or more"),
            ]
        };
        let diff_span = (left(1 + trees), left(2 * trees) - GAP);
        let shadow_span = (left(0), left(1) - GAP);
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (l.width, l.height)).into_drawing_area();
            for p in &panels {
                let (x0, y0) = (p.x as i32 - 1, top as i32 - 1);
                let (x1, y1) = (x0 + l.side as i32 + 1, y0 + l.side as i32 + 1);
                root.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.mix(0.5)))?;
            }
            colour_bar(&root, shadow_span, bar_y, |t| ramp(&[SHADOWED, LIT], t))?;
            if trees > 0 {
                colour_bar(&root, heat_span, bar_y, |t| heat(t, 1.0))?;
            }
            if trees > 1 {
                colour_bar(&root, diff_span, bar_y, |t| diverging(2.0 * t - 1.0, 1.0))?;
            }
            root.present().context("cannot draw the picture")?;
        }
        let mut canvas = Canvas {
            rgb: &mut rgb,
            width: l.width,
            height: l.height,
            font: font()?,
        };
        canvas.text(self.caption, 17.0, GAP as f32, 8.0, Align::Left);
        for p in &panels {
            let cx = (p.x + l.side / 2) as f32;
            canvas.text(&p.title, 16.0, cx, CAPTION_H as f32, Align::Centre);
            canvas.text(&p.subtitle, 14.0, cx, CAPTION_H as f32 + 20.0, Align::Centre);
        }
        let shadow_labels = ["none".to_owned(), "half".to_owned(), "all".to_owned()];
        let bars = [
            (shadow_span, shadow_labels, "lights a pixel sees"),
            (
                heat_span,
                heat_labels,
                // One heatmap is one panel wide: the short wording fits it.
                if trees > 1 {
                    "box + triangle tests per pixel (its shadow rays summed), one scale for every heatmap"
                } else {
                    "box + triangle tests per pixel"
                },
            ),
            (diff_span, diff_labels, "change in tests per pixel"),
        ];
        for ((x0, x1), labels, text) in bars.into_iter().take(1 + trees.min(2)) {
            let y = (bar_y + BAR_H + 6) as f32;
            let (x0, x1) = (x0 as f32, x1 as f32);
            let [lo, mid, hi] = labels;
            canvas.text(&lo, 13.0, x0, y, Align::Left);
            canvas.text(&mid, 13.0, (x0 + x1) / 2.0, y, Align::Centre);
            canvas.text(&hi, 13.0, x1, y, Align::Right);
            canvas.text(text, 13.0, (x0 + x1) / 2.0, y + 20.0, Align::Centre);
        }
        encode_png(&rgb, l.width, l.height)
    }

    /// Paint one panel at `(x0, y0)`: `colour(pixel)`, or the empty pattern
    /// where it gives `None`.
    fn paint(&self, rgb: &mut [u8], l: &Layout, x0: u32, y0: u32, colour: impl Fn(usize) -> Option<[u8; 3]>) {
        let n = self.render.resolution;
        for y in 0..l.side {
            for x in 0..l.side {
                let p = ((y / l.scale) * n + x / l.scale) as usize;
                let c = colour(p).unwrap_or_else(|| empty(x, y));
                let at = (((y0 + y) * l.width + x0 + x) * 3) as usize;
                rgb[at..at + 3].copy_from_slice(&c);
            }
        }
    }
}

/// A horizontal colour bar from `x0` to `x1` at `y`, `colour` of 0 to 1
/// along it, with ticks at its ends and middle (labelled by the caller).
fn colour_bar<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    (x0, x1): (u32, u32),
    y: u32,
    colour: impl Fn(f64) -> [u8; 3],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let (x0, x1, y, h) = (x0 as i32, x1 as i32, y as i32, BAR_H as i32);
    let width = (x1 - x0).max(1);
    for x in x0..=x1 {
        let [r, g, b] = colour(f64::from(x - x0) / f64::from(width));
        root.draw(&PathElement::new([(x, y), (x, y + h)], RGBColor(r, g, b)))?;
    }
    root.draw(&Rectangle::new([(x0, y), (x1, y + h)], BLACK.mix(0.5)))?;
    for x in [x0, (x0 + x1) / 2, x1] {
        root.draw(&PathElement::new([(x, y + h), (x, y + h + 4)], BLACK))?;
    }
    Ok(())
}

/// `rgb` (8-bit RGB, row-major) as a PNG.
fn encode_png(rgb: &[u8], width: u32, height: u32) -> anyhow::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Best);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut writer = encoder.write_header().context("cannot encode the PNG")?;
    writer.write_image_data(rgb).context("cannot encode the PNG")?;
    writer.finish().context("cannot encode the PNG")?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use srdh_eval::eval::Counts;
    use srdh_eval::render::TreeCost;

    fn decode(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
        let mut reader = png::Decoder::new(bytes).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        (info.width, info.height, buf)
    }

    /// A 4×4 render: the top row misses, the costs rise along the pixels.
    fn tiny() -> Render {
        let lit = (0..16)
            .map(|p| (p >= 4).then_some((p % 3) as f32 / 2.0))
            .collect();
        let tree = |k: u64| TreeCost {
            per_pixel: (0..16).map(|p| if p >= 4 { k * p } else { 0 }).collect(),
            counts: Counts {
                rays: 12,
                ..Counts::default()
            },
        };
        Render {
            resolution: 4,
            lit,
            trees: vec![tree(2), tree(1)],
        }
    }

    /// Each heatmap and difference pixel has the colour of its number.
    #[test]
    fn panels_show_the_numbers_in_their_colours() {
        let render = tiny();
        let labels = ["sah".to_owned(), "srdh".to_owned()];
        let figure = Figure {
            render: &render,
            labels: &labels,
            caption: "tiny",
        };
        let l = figure.layout();
        assert_eq!((l.scale, l.side), (64, 256));
        let (w, h, rgb) = decode(&figure.png().unwrap());
        assert_eq!((w, h), (l.width, l.height));
        let at = |panel: u32, p: u32| {
            // The middle of render pixel p in panel `panel`.
            let x = GAP + panel * (l.side + GAP) + (p % 4) * l.scale + l.scale / 2;
            let y = CAPTION_H + TITLE_H + (p / 4) * l.scale + l.scale / 2;
            let i = ((y * w + x) * 3) as usize;
            [rgb[i], rgb[i + 1], rgb[i + 2]]
        };
        for p in 4..16u32 {
            let (a, b) = (f64::from(2 * p), f64::from(p));
            assert_eq!(at(1, p), heat(a, l.heat_max), "pixel {p}");
            assert_eq!(at(2, p), heat(b, l.heat_max), "pixel {p}");
            assert_eq!(at(3, p), diverging(b - a, l.diff_max), "pixel {p}");
        }
        // Lit fractions (p mod 3) / 2: pixel 6 sees no light, pixel 5 all.
        assert_eq!(at(0, 6), SHADOWED);
        assert_eq!(at(0, 5), LIT);
        // Misses are the empty pattern in every panel.
        for panel in 0..4 {
            assert!(at(panel, 1)[0] >= 226 && at(panel, 1) == [at(panel, 1)[0]; 3]);
        }
    }

    #[test]
    fn labels_must_match_the_trees() {
        let render = tiny();
        let labels = ["one".to_owned()];
        let figure = Figure {
            render: &render,
            labels: &labels,
            caption: "",
        };
        assert!(figure.png().is_err());
    }

    #[test]
    fn scales_end_at_their_colours() {
        assert_eq!(heat(0.0, 10.0), VIRIDIS[0]);
        assert_eq!(heat(25.0, 10.0), VIRIDIS[8]);
        assert_eq!(diverging(0.0, 3.0), RED_BLUE[2]);
        assert_eq!(diverging(-3.0, 3.0), RED_BLUE[0]);
        assert_eq!(diverging(f64::NAN, 3.0), RED_BLUE[0]);
    }
}

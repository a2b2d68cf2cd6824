//! Area-curve plots, read as a CTA report is read: area and circle-equivalent diameter against
//! s along each root-to-leaf path (or one path, or one branch), the healthy trend dashed,
//! stenoses red and dilations blue, their labels in a band above each panel.
//!
//! Text is set in Ubuntu Light embedded from `epaint_default_fonts` through plotters'
//! pure-Rust `ab_glyph` renderer, so plots need no system font or fontconfig.

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{Context, Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use super::area::{AreaCurve, AreaSample};
use super::lesions::{Lesion, LesionKind, Trend};
use super::paths::PathSpan;

/// Width of the plot, and the height of one path's pair of panels, in pixels (PNG) or user
/// units (SVG); the title band is [`TITLE_HEIGHT`] on top.
const WIDTH: u32 = 1200;
const PATH_HEIGHT: u32 = 700;
const TITLE_HEIGHT: u32 = 50;
const MARGIN: u32 = 12;
const Y_LABEL_AREA: u32 = 60;
const X_LABEL_AREA: u32 = 40;
/// Width of the key right of each panel.
const LEGEND_WIDTH: u32 = 150;
/// Height of one row of lesion labels in the band above a panel.
const LABEL_ROW: f64 = 22.0;
/// Horizontal gap kept between labels in one row.
const LABEL_GAP: f64 = 8.0;
const LABEL_FONT: u32 = 16;
/// The colours of junction samples, stenoses and dilations (or aneurysms), sRGB: the PNG's
/// and the explorer's panel's.
pub const JUNCTION_RGB: [u8; 3] = [170, 170, 170];
pub const STENOSIS_RGB: [u8; 3] = [210, 30, 30];
pub const DILATION_RGB: [u8; 3] = [30, 90, 210];
const JUNCTION_COLOUR: RGBColor = rgb(JUNCTION_RGB);
const STENOSIS_COLOUR: RGBColor = rgb(STENOSIS_RGB);
const DILATION_COLOUR: RGBColor = rgb(DILATION_RGB);

const fn rgb([r, g, b]: [u8; 3]) -> RGBColor {
    RGBColor(r, g, b)
}
/// Branch colours along a path: neither red nor blue, which mark lesions.
const BRANCH_COLOURS: [RGBColor; 6] = [
    RGBColor(20, 20, 20),
    RGBColor(0, 140, 80),
    RGBColor(150, 60, 170),
    RGBColor(210, 130, 0),
    RGBColor(0, 150, 160),
    RGBColor(130, 90, 40),
];

/// One branch's piece of a path: its curve placed on the path's s axis.
#[derive(Clone, Copy)]
pub struct PlotSegment<'a> {
    pub name: &'a str,
    pub curve: &'a AreaCurve,
    pub lesions: &'a [Lesion],
    /// The healthy diameter trend of the branch, drawn dashed; none is drawn without one.
    pub trend: Option<Trend>,
    /// Where the path runs on the branch: the curve is drawn over the span's `from..=to`, and
    /// the lesions whose extreme lies there.
    pub span: PathSpan,
}

impl<'a> PlotSegment<'a> {
    /// The whole of one branch's curve, a path of its own.
    pub fn whole(curve: &'a AreaCurve, lesions: &'a [Lesion], trend: Option<Trend>) -> Self {
        PlotSegment {
            name: &curve.name,
            curve,
            lesions,
            trend,
            span: PathSpan {
                branch: curve.branch,
                offset: 0.0,
                from: 0.0,
                to: curve.length,
                reversed: false,
            },
        }
    }

    /// The path's s of the branch's `s`.
    pub fn path_s(&self, s: f64) -> f64 {
        self.span.path_s(s)
    }

    /// The branch's s of the path's `s`.
    pub fn branch_s(&self, s: f64) -> f64 {
        self.span.branch_s(s)
    }

    /// The samples that are drawn, on the path's axis.
    pub fn placed(&self) -> Vec<AreaSample> {
        self.curve
            .samples
            .iter()
            .filter(|p| (self.span.from..=self.span.to).contains(&p.s))
            .map(|&p| AreaSample {
                s: self.path_s(p.s),
                ..p
            })
            .collect()
    }

    /// The lesions that are drawn: those whose extreme lies on the drawn part.
    pub fn drawn_lesions(&self) -> impl Iterator<Item = &'a Lesion> + use<'a> {
        let range = self.span.from..=self.span.to;
        self.lesions.iter().filter(move |l| range.contains(&l.s))
    }
}

/// Branches, each the child of the one before (a root first for a whole path), on one
/// continuous s axis.
pub struct PlotPath<'a> {
    pub segments: Vec<PlotSegment<'a>>,
}

/// What a plot draws of one branch: its area curve, its lesions and its healthy trend.
pub type BranchCurves<'a> = (&'a AreaCurve, &'a [Lesion], Option<Trend>);

impl<'a> PlotPath<'a> {
    /// The path along `spans` ([`super::paths::path_spans`]), each branch's curves from `of`;
    /// `None` where `of` has none for a branch.
    pub fn along(
        spans: &[PathSpan],
        of: impl Fn(usize) -> Option<BranchCurves<'a>>,
    ) -> Option<PlotPath<'a>> {
        let segments = spans
            .iter()
            .map(|&span| {
                let (curve, lesions, trend) = of(span.branch)?;
                Some(PlotSegment {
                    name: &curve.name,
                    curve,
                    lesions,
                    trend,
                    span,
                })
            })
            .collect::<Option<Vec<_>>>()?;
        Some(PlotPath { segments })
    }

    /// The segment whose drawn part holds the path's `s`, the first at a boundary.
    pub fn segment_at(&self, s: f64) -> Option<&PlotSegment<'a>> {
        self.segments
            .iter()
            .find(|g| (g.span.offset..=g.span.end()).contains(&s))
    }

    /// The path's s where it ends.
    pub fn length(&self) -> f64 {
        self.segments.last().map_or(0.0, |g| g.span.end())
    }

    /// "CCA > ICA".
    pub fn heading(&self) -> String {
        self.segments
            .iter()
            .map(|g| g.name)
            .collect::<Vec<_>>()
            .join(" > ")
    }
}

/// Writes a plot of `paths` to `path`, PNG or SVG by its extension, `title` (the scene's
/// name) on top. Per path, stacked: area (mm^2, upper panel) and circle-equivalent diameter
/// (mm, lower panel) against the path's s, one colour per branch; each branch's healthy trend
/// dashed (d_trend in the diameter panel, pi/4 d_trend^2 in the area panel), a key on the
/// right; lesion extents
/// shaded, stenoses red and dilations or aneurysms blue, each labelled with % area and %
/// diameter stenosis (or % dilation) in a band above the panel, on a leader to its extreme
/// ([`layout_labels`]: labels never overlap the curves or each other); junction samples grey,
/// invalid samples left out. The plot is drawn in memory and written by
/// [`crate::io::files::write_atomically`], so `path` is never left half written.
pub fn plot_area(title: &str, paths: &[PlotPath<'_>], path: &Path) -> Result<()> {
    register_fonts()?;
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let size = (
        WIDTH,
        TITLE_HEIGHT + PATH_HEIGHT * paths.len().max(1) as u32,
    );
    let bytes = match extension.as_deref() {
        Some("png") => {
            let (width, height) = size;
            let mut rgb = vec![0; 3 * width as usize * height as usize];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
                draw(&root, title, paths)?;
                root.present()?;
            }
            let rgba: Vec<u8> = rgb
                .chunks(3)
                .flat_map(|c| [c[0], c[1], c[2], 255])
                .collect();
            crate::io::png::encode_png(width, height, &rgba)?
        }
        Some("svg") => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
                draw(&root, title, paths)?;
                root.present()?;
            }
            svg.into_bytes()
        }
        _ => bail!("{}: a plot must end in .png or .svg", path.display()),
    };
    crate::io::files::write_atomically(path, &bytes)
        .with_context(|| format!("{}: cannot write the plot", path.display()))
}

/// Registers the embedded font as plotters' sans-serif, once per process.
pub(crate) fn register_fonts() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        )
        .is_ok()
    });
    if !ok {
        bail!("the embedded plot font could not be read");
    }
    Ok(())
}

/// Which quantity a panel shows.
#[derive(Clone, Copy)]
enum Quantity {
    Area,
    Diameter,
}

impl Quantity {
    fn of(self, p: &AreaSample) -> f64 {
        match self {
            Quantity::Area => p.area,
            Quantity::Diameter => p.ce_diameter,
        }
    }

    /// The quantity of a circle of diameter `d`.
    fn of_diameter(self, d: f64) -> f64 {
        match self {
            Quantity::Area => std::f64::consts::FRAC_PI_4 * d * d,
            Quantity::Diameter => d,
        }
    }

    fn axis(self) -> &'static str {
        match self {
            Quantity::Area => "area (mm\u{b2})",
            Quantity::Diameter => "circle-equivalent diameter (mm)",
        }
    }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    paths: &[PlotPath<'_>],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (band, mut rest) = root.split_vertically(TITLE_HEIGHT);
    band.draw(&Text::new(
        title.to_owned(),
        (MARGIN as i32, 10),
        ("sans-serif", 30).into_font().color(&BLACK),
    ))?;
    for path in paths {
        let (block, below) = rest.split_vertically(PATH_HEIGHT);
        rest = below;
        let (top, bottom) = block.split_vertically(PATH_HEIGHT / 2);
        panel(&top, path, Quantity::Area)?;
        panel(&bottom, path, Quantity::Diameter)?;
    }
    Ok(())
}

/// The largest finite value of `values`, or 0.
fn finite_max(values: impl Iterator<Item = f64>) -> f64 {
    values.filter(|v| v.is_finite()).fold(0.0, f64::max)
}

/// A label's rectangle in pixels: left, top, width, height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabelBox {
    pub x: f64,
    pub y: f64,
    pub width: f64,
    pub height: f64,
}

impl LabelBox {
    /// Whether the two rectangles share interior points (touching edges do not).
    pub fn intersects(&self, other: &LabelBox) -> bool {
        self.x < other.x + other.width
            && other.x < self.x + self.width
            && self.y < other.y + other.height
            && other.y < self.y + self.height
    }
}

/// Places labels in rows of height `LABEL_ROW` from y = 0 down, for a band `band_width`
/// wide: label i (anchor x `anchors[i].0`, width `anchors[i].1`) is centred on its anchor,
/// moved inside [0, band_width] where it would stick out, and put in the first row where it
/// keeps `LABEL_GAP` from every label already there (anchors taken left to right). Returns
/// the boxes in the order of `anchors`; no two intersect, whatever the anchors.
pub fn layout_labels(anchors: &[(f64, f64)], band_width: f64) -> Vec<LabelBox> {
    let mut order: Vec<usize> = (0..anchors.len()).collect();
    order.sort_by(|&i, &j| anchors[i].0.total_cmp(&anchors[j].0));
    let mut boxes = vec![
        LabelBox {
            x: 0.0,
            y: 0.0,
            width: 0.0,
            height: 0.0
        };
        anchors.len()
    ];
    // Per row, the right edge of its rightmost label.
    let mut rows: Vec<f64> = Vec::new();
    for i in order {
        let (anchor, width) = anchors[i];
        let width = width.max(0.0);
        let x = (anchor - width / 2.0).min(band_width - width).max(0.0);
        let row = match rows.iter().position(|&right| x >= right + LABEL_GAP) {
            Some(row) => row,
            None => {
                rows.push(f64::NEG_INFINITY);
                rows.len() - 1
            }
        };
        rows[row] = x + width;
        boxes[i] = LabelBox {
            x,
            y: row as f64 * LABEL_ROW,
            width,
            height: LABEL_ROW,
        };
    }
    boxes
}

/// The colour of a lesion of `kind`: stenoses red, dilations and aneurysms blue (sRGB).
pub fn lesion_rgb(kind: LesionKind) -> [u8; 3] {
    match kind {
        LesionKind::Stenosis => STENOSIS_RGB,
        LesionKind::Dilation | LesionKind::Aneurysm => DILATION_RGB,
    }
}

fn kind_colour(kind: LesionKind) -> RGBColor {
    rgb(lesion_rgb(kind))
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    path: &PlotPath<'_>,
    quantity: Quantity,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let samples: Vec<Vec<AreaSample>> = path.segments.iter().map(PlotSegment::placed).collect();
    let valid = || samples.iter().flatten().filter(|p| p.valid);
    let s_max = finite_max(valid().map(|p| p.s)).max(1e-3);
    let trend_max = path
        .segments
        .iter()
        .zip(&samples)
        .filter_map(|(g, placed)| {
            let t = g.trend?;
            let ends = [placed.first()?.s, placed.last()?.s];
            Some(finite_max(
                ends.into_iter()
                    .map(|s| quantity.of_diameter(t.diameter(g.branch_s(s)))),
            ))
        })
        .fold(0.0, f64::max);
    let y_max = 1.1
        * finite_max(valid().map(|p| quantity.of(p)))
            .max(trend_max)
            .max(1e-3);

    // The labels' band: plotters puts the plotting area between the left margin plus the
    // y-label area and the right margin, so s maps to x there.
    let (width, _) = area.dim_in_pixel();
    let left = f64::from(MARGIN + Y_LABEL_AREA);
    let right = f64::from(width) - f64::from(MARGIN + LEGEND_WIDTH);
    let x_of = |s: f64| left + (right - left) * s / s_max;
    let font = ("sans-serif", LABEL_FONT).into_font();
    let mut labels = Vec::new();
    for g in &path.segments {
        for l in g.drawn_lesions() {
            let text = lesion_label(l);
            let (w, _) = area.estimate_text_size(&text, &font.clone().into())?;
            labels.push((l, g.path_s(l.s), text, f64::from(w)));
        }
    }
    let anchors: Vec<(f64, f64)> = labels
        .iter()
        .map(|(_, s, _, w)| (x_of(*s) - left, *w))
        .collect();
    let boxes = layout_labels(&anchors, right - left);
    let rows = boxes
        .iter()
        .map(|b| (b.y / LABEL_ROW) as u32 + 1)
        .max()
        .unwrap_or(0);
    let band = rows * LABEL_ROW as u32 + 10;

    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .margin_top(MARGIN + band)
        .margin_right(MARGIN + LEGEND_WIDTH)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(0.0..s_max, 0.0..y_max)?;
    chart
        .configure_mesh()
        .x_desc(format!("s along {} (mm)", path.heading()))
        .y_desc(quantity.axis())
        .draw()?;
    for g in &path.segments {
        for l in g.drawn_lesions() {
            let shade = kind_colour(l.kind).mix(0.15).filled();
            let ends = [l.start.max(g.span.from), l.end.min(g.span.to)].map(|s| g.path_s(s));
            chart.draw_series(std::iter::once(Rectangle::new(
                [(ends[0], 0.0), (ends[1], y_max)],
                shade,
            )))?;
        }
    }
    for (i, (g, placed)) in path.segments.iter().zip(&samples).enumerate() {
        let colour = BRANCH_COLOURS[i % BRANCH_COLOURS.len()];
        if let (Some(t), Some(first), Some(last)) = (g.trend, placed.first(), placed.last()) {
            // pi/4 d^2 is not a line: sampled every mm.
            let n = ((last.s - first.s).ceil() as usize).max(1);
            let points: Vec<(f64, f64)> = (0..=n)
                .map(|k| {
                    let s = first.s + (last.s - first.s) * k as f64 / n as f64;
                    (s, quantity.of_diameter(t.diameter(g.branch_s(s))))
                })
                .collect();
            chart.draw_series(DashedLineSeries::new(
                points,
                8,
                6,
                colour.mix(0.8).stroke_width(1),
            ))?;
        }
        for (junction, run) in runs(placed) {
            let line = if junction {
                JUNCTION_COLOUR.stroke_width(2)
            } else {
                colour.stroke_width(2)
            };
            chart.draw_series(LineSeries::new(
                run.iter().map(|p| (p.s, quantity.of(p))),
                line,
            ))?;
        }
    }
    for (&(l, s, ref text, _), b) in labels.iter().zip(&boxes) {
        let colour = kind_colour(l.kind);
        let value = quantity.of_diameter(2.0 * (l.area / std::f64::consts::PI).sqrt());
        chart.draw_series(std::iter::once(Cross::new(
            (s, value),
            6,
            colour.stroke_width(2),
        )))?;
        chart.draw_series(DashedLineSeries::new(
            [(s, value), (s, y_max)],
            3,
            3,
            colour.mix(0.6).stroke_width(1),
        ))?;
        // The leader's upper part, in the band: from the plot's top to the label's bottom.
        let top = (MARGIN + band) as i32;
        let label_bottom = (MARGIN as f64 + b.y + b.height) as i32 - 2;
        let centre = (left + b.x + b.width / 2.0) as i32;
        area.draw(&PathElement::new(
            [(x_of(s) as i32, top), (centre, label_bottom)],
            colour.mix(0.6).stroke_width(1),
        ))?;
        area.draw(&Text::new(
            text.clone(),
            ((left + b.x) as i32, (MARGIN as f64 + b.y + 2.0) as i32),
            font.clone().color(&colour),
        ))?;
    }
    legend(area, path, (right as i32 + 16, (MARGIN + band) as i32))?;
    Ok(())
}

/// The key, in the margin right of the plot from `corner` down: the path's branches in their
/// colours, the trend, junction samples and the two lesion colours.
fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    path: &PlotPath<'_>,
    (x, y): (i32, i32),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let font = ("sans-serif", LABEL_FONT).into_font();
    let mut entries: Vec<(&str, RGBColor, bool)> = path
        .segments
        .iter()
        .enumerate()
        .map(|(i, g)| (g.name, BRANCH_COLOURS[i % BRANCH_COLOURS.len()], false))
        .collect();
    entries.push(("junction", JUNCTION_COLOUR, false));
    entries.push(("stenosis", STENOSIS_COLOUR, true));
    entries.push(("dilation", DILATION_COLOUR, true));
    let row = LABEL_ROW as i32;
    for (k, &(name, colour, swatch)) in entries.iter().enumerate() {
        let y = y + k as i32 * row;
        if swatch {
            area.draw(&Rectangle::new(
                [(x, y + 3), (x + 22, y + row - 5)],
                colour.mix(0.3).filled(),
            ))?;
        } else {
            area.draw(&PathElement::new(
                [(x, y + row / 2), (x + 22, y + row / 2)],
                colour.stroke_width(2),
            ))?;
        }
        area.draw(&Text::new(name.to_owned(), (x + 30, y + 2), font.clone()))?;
    }
    let y = y + entries.len() as i32 * row + row / 2;
    for dash in 0..3 {
        area.draw(&PathElement::new(
            [(x + 9 * dash, y), (x + 9 * dash + 5, y)],
            BLACK.mix(0.8).stroke_width(1),
        ))?;
    }
    area.draw(&Text::new("healthy trend", (x + 30, y - row / 2 + 2), font))?;
    Ok(())
}

/// "62% area / 38% diameter" for a stenosis, "aneurysm +100% diameter" for a dilation: the
/// label of a lesion in the PNG and in the explorer's panel.
pub fn lesion_label(lesion: &Lesion) -> String {
    let percent = |x: f64| (100.0 * x).round();
    match lesion.kind {
        LesionKind::Stenosis => format!(
            "{}% area / {}% diameter",
            percent(lesion.area_stenosis),
            percent(lesion.diameter_stenosis)
        ),
        LesionKind::Dilation => format!("dilation +{}% diameter", percent(lesion.dilation)),
        LesionKind::Aneurysm => format!("aneurysm +{}% diameter", percent(lesion.dilation)),
    }
}

/// Maximal polylines of consecutive valid samples, split where the junction flag changes;
/// each run shares its first sample with the run before, so the line is unbroken.
pub fn runs(samples: &[AreaSample]) -> Vec<(bool, Vec<AreaSample>)> {
    let mut runs: Vec<(bool, Vec<AreaSample>)> = Vec::new();
    let mut previous: Option<AreaSample> = None;
    for &p in samples {
        if !p.valid {
            previous = None;
            continue;
        }
        match (runs.last_mut(), previous) {
            (Some((junction, run)), Some(_)) if *junction == p.junction => run.push(p),
            (_, Some(prev)) => runs.push((p.junction || prev.junction, vec![prev, p])),
            (_, None) => runs.push((p.junction, vec![p])),
        }
        previous = Some(p);
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Many lesions, clustered and spread, wide and narrow, at the band's edges: no two label
    /// boxes intersect, each lies inside the band, and each is in a row.
    #[test]
    fn label_boxes_never_overlap() {
        let mut seed = 12345_u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..200 {
            let band = 1000.0;
            let count = 1 + trial % 40;
            let anchors: Vec<(f64, f64)> = (0..count)
                .map(|_| {
                    let x = if trial % 3 == 0 {
                        500.0 + 20.0 * next()
                    } else {
                        band * next()
                    };
                    (x, 40.0 + 200.0 * next())
                })
                .collect();
            let boxes = layout_labels(&anchors, band);
            assert_eq!(boxes.len(), anchors.len());
            for (i, a) in boxes.iter().enumerate() {
                assert!(a.x >= 0.0 && a.x + a.width <= band + 1e-9, "{a:?}");
                assert_eq!(a.y % LABEL_ROW, 0.0, "{a:?}");
                for b in &boxes[i + 1..] {
                    assert!(!a.intersects(b), "trial {trial}: {a:?} and {b:?}");
                }
            }
        }
        // Labels far apart share the first row, centred on their anchors.
        let boxes = layout_labels(&[(100.0, 50.0), (500.0, 50.0)], 1000.0);
        assert_eq!(
            boxes[0],
            LabelBox {
                x: 75.0,
                y: 0.0,
                width: 50.0,
                height: LABEL_ROW
            }
        );
        assert_eq!(boxes[1].y, 0.0);
        assert!(layout_labels(&[], 1000.0).is_empty());
    }
}

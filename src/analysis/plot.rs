//! Area-curve plots: area and circle-equivalent diameter against s, lesions marked.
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
use super::lesions::{Lesion, LesionKind};

/// Plot size in pixels (PNG) or user units (SVG).
const SIZE: (u32, u32) = (1200, 900);
const JUNCTION_COLOUR: RGBColor = RGBColor(170, 170, 170);

/// One branch to plot: its name, area curve and lesions.
pub type PlotCurve<'a> = (&'a str, &'a AreaCurve, &'a [Lesion]);

/// Writes a plot of `curves` to `path`, PNG or SVG by its extension: area (mm^2, top panel)
/// and circle-equivalent diameter (mm, bottom panel) against s for each branch, lesion extents
/// shaded and labelled with % area and % diameter stenosis (or % dilation) at the extreme,
/// junction samples grey, invalid samples left out. The plot is drawn in memory and written
/// by [`crate::files::write_atomically`], so `path` is never left half written.
pub fn plot_area(curves: &[PlotCurve<'_>], path: &Path) -> Result<()> {
    register_fonts()?;
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let bytes = match extension.as_deref() {
        Some("png") => {
            let (width, height) = SIZE;
            let mut rgb = vec![0; 3 * width as usize * height as usize];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
                draw(&root, curves)?;
                root.present()?;
            }
            let rgba: Vec<u8> = rgb
                .chunks(3)
                .flat_map(|c| [c[0], c[1], c[2], 255])
                .collect();
            crate::render::encode_png(width, height, &rgba)?
        }
        Some("svg") => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
                draw(&root, curves)?;
                root.present()?;
            }
            svg.into_bytes()
        }
        _ => bail!("{}: a plot must end in .png or .svg", path.display()),
    };
    crate::files::write_atomically(path, &bytes)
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

    fn axis(self) -> &'static str {
        match self {
            Quantity::Area => "area (mm\u{b2})",
            Quantity::Diameter => "circle-equivalent diameter (mm)",
        }
    }
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, curves: &[PlotCurve<'_>]) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(SIZE.1 / 2);
    panel(&top, curves, Quantity::Area)?;
    panel(&bottom, curves, Quantity::Diameter)?;
    Ok(())
}

/// The largest finite value of `values`, or 0.
fn finite_max(values: impl Iterator<Item = f64>) -> f64 {
    values.filter(|v| v.is_finite()).fold(0.0, f64::max)
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    curves: &[PlotCurve<'_>],
    quantity: Quantity,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let valid = || {
        curves
            .iter()
            .flat_map(|(_, c, _)| c.samples.iter().filter(|p| p.valid))
    };
    let s_max = finite_max(valid().map(|p| p.s)).max(1e-3);
    let y_max = 1.15 * finite_max(valid().map(|p| quantity.of(p))).max(1e-3);
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..s_max, 0.0..y_max)?;
    chart
        .configure_mesh()
        .x_desc("s (mm)")
        .y_desc(quantity.axis())
        .draw()?;
    for (i, &(name, curve, lesions)) in curves.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        for lesion in lesions {
            let shade = colour.mix(0.15).filled();
            chart.draw_series(std::iter::once(Rectangle::new(
                [(lesion.start, 0.0), (lesion.end, y_max)],
                shade,
            )))?;
        }
        for (junction, run) in runs(&curve.samples) {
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
        chart
            .draw_series(LineSeries::new(std::iter::empty(), colour.stroke_width(2)))?
            .label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
        for lesion in lesions {
            let value = match quantity {
                Quantity::Area => lesion.area,
                Quantity::Diameter => 2.0 * (lesion.area / std::f64::consts::PI).sqrt(),
            };
            let point = (lesion.s, value);
            chart.draw_series(std::iter::once(Cross::new(
                point,
                6,
                colour.stroke_width(2),
            )))?;
            chart.draw_series(std::iter::once(Text::new(
                lesion_label(lesion),
                point,
                ("sans-serif", 16).into_font().color(&BLACK),
            )))?;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// "62% area / 38% diameter" for a stenosis, "aneurysm +100% diameter" for a dilation.
fn lesion_label(lesion: &Lesion) -> String {
    let percent = |x: f64| (100.0 * x).round();
    match lesion.kind {
        LesionKind::Stenosis => format!(
            " {}% area / {}% diameter",
            percent(lesion.area_stenosis),
            percent(lesion.diameter_stenosis)
        ),
        LesionKind::Dilation => format!(" dilation +{}% diameter", percent(lesion.dilation)),
        LesionKind::Aneurysm => format!(" aneurysm +{}% diameter", percent(lesion.dilation)),
    }
}

/// Maximal polylines of consecutive valid samples, split where the junction flag changes;
/// each run shares its first sample with the run before, so the line is unbroken.
fn runs(samples: &[AreaSample]) -> Vec<(bool, Vec<AreaSample>)> {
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

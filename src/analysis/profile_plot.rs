//! The area plot of a path: A(s) (or the circle-equivalent diameter) along its branches on
//! one continuous s axis, as `angioscope area --plot` draws it ([`crate::analysis::plot`]:
//! the same paths, colours and labels): each branch's healthy trend dashed, junction samples
//! grey, lesion extents shaded and their extremes marked and labelled, stenoses red and
//! dilations blue, the boundaries between branches as grey vertical lines and the camera's s
//! as a green one. The explorer's bottom panel and a recording's overlay draw it.

use egui::Color32;
use egui_plot::{Line, LineStyle, Plot, PlotPoints, PlotResponse, Points, Span, Text, VLine};

use crate::analysis::plot::{JUNCTION_RGB, lesion_label, lesion_rgb, runs};
use crate::analysis::{LesionKind, PlotPath};

/// What the plot shows against s.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Quantity {
    #[default]
    Area,
    Diameter,
}

impl Quantity {
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Area => "mm²",
            Quantity::Diameter => "mm",
        }
    }

    fn of(self, area: f64, diameter: f64) -> f64 {
        match self {
            Quantity::Area => area,
            Quantity::Diameter => diameter,
        }
    }

    /// The quantity of a circle of diameter `d`.
    fn of_diameter(self, d: f64) -> f64 {
        self.of(std::f64::consts::FRAC_PI_4 * d * d, d)
    }
}

pub const LESION: Color32 = Color32::from_rgb(230, 80, 60);
pub const MARKER: Color32 = Color32::from_rgb(80, 200, 120);
const CURVE: Color32 = Color32::from_rgb(120, 170, 240);
const BOUNDARY: Color32 = Color32::from_gray(140);

fn colour([r, g, b]: [u8; 3]) -> Color32 {
    Color32::from_rgb(r, g, b)
}

/// Draws the plot of `path` into `ui` (`id` keeps its state apart from other plots), with
/// `marker` as the camera's s on the path. `compact` drops the axis labels, the lesions'
/// labels and the hover readout, for an overlay on a video.
pub fn profile_plot(
    ui: &mut egui::Ui,
    id: &str,
    path: &PlotPath<'_>,
    quantity: Quantity,
    marker: Option<f64>,
    compact: bool,
) -> PlotResponse<()> {
    let unit = quantity.unit();
    let name = match quantity {
        Quantity::Area => "area (mm²)",
        Quantity::Diameter => "diameter (mm)",
    };
    let mut plot = Plot::new(id).include_y(0.0).allow_scroll(false);
    plot = if compact {
        plot.allow_drag(false)
            .allow_zoom(false)
            .allow_boxed_zoom(false)
            .allow_double_click_reset(false)
            .show_x(false)
            .show_y(false)
    } else {
        plot.x_axis_label(format!("s along {} (mm)", path.heading()))
            .y_axis_label(name)
            .label_formatter(move |hover| {
                let p = match hover {
                    egui_plot::HoverPosition::NearDataPoint { position, .. } => position,
                    egui_plot::HoverPosition::Elsewhere { position } => position,
                };
                Some(format!("s = {:.2} mm\n{:.2} {unit}", p.x, p.y))
            })
    };
    plot.show(ui, |plot_ui| {
        for (k, g) in path.segments.iter().enumerate() {
            for l in g.drawn_lesions() {
                let ends = [l.start.max(g.span.from), l.end.min(g.span.to)].map(|s| g.path_s(s));
                let shade = colour(lesion_rgb(l.kind)).gamma_multiply(0.15);
                plot_ui.add(
                    Span::new("", ends[0].min(ends[1])..=ends[0].max(ends[1]))
                        .fill(shade)
                        .border_width(0.0),
                );
            }
            let placed = g.placed();
            if let (Some(t), Some(first), Some(last)) = (g.trend, placed.first(), placed.last()) {
                // pi/4 d^2 is not a line: sampled every mm.
                let n = ((last.s - first.s).abs().ceil() as usize).max(1);
                let trend: Vec<[f64; 2]> = (0..=n)
                    .map(|i| {
                        let s = first.s + (last.s - first.s) * i as f64 / n as f64;
                        [s, quantity.of_diameter(t.diameter(g.branch_s(s)))]
                    })
                    .collect();
                plot_ui.line(
                    Line::new("healthy trend", PlotPoints::from(trend))
                        .color(CURVE.gamma_multiply(0.7))
                        .style(LineStyle::dashed_loose()),
                );
            }
            for (junction, run) in runs(&placed) {
                let points: Vec<[f64; 2]> = run
                    .iter()
                    .map(|p| [p.s, quantity.of(p.area, p.ce_diameter)])
                    .collect();
                let (label, line) = if junction {
                    ("junction", colour(JUNCTION_RGB))
                } else {
                    (g.name, CURVE)
                };
                plot_ui.line(Line::new(label, PlotPoints::from(points)).color(line));
            }
            if k > 0 {
                plot_ui.add(
                    VLine::new(format!("{} leaves here", g.name), g.span.offset)
                        .color(BOUNDARY)
                        .style(LineStyle::dashed_dense()),
                );
            }
            for l in g.drawn_lesions() {
                let s = g.path_s(l.s);
                let d = 2.0 * (l.area / std::f64::consts::PI).sqrt();
                let v = quantity.of(l.area, d);
                let label = lesion_label(l);
                let tint = colour(lesion_rgb(l.kind));
                plot_ui.add(
                    Points::new(label.clone(), vec![[s, v]])
                        .radius(if compact { 3.0 } else { 5.0 })
                        .color(tint),
                );
                if !compact {
                    let anchor = if l.kind == LesionKind::Stenosis {
                        egui::Align2::LEFT_TOP
                    } else {
                        egui::Align2::LEFT_BOTTOM
                    };
                    plot_ui.text(
                        Text::new(label.clone(), egui_plot::PlotPoint::new(s, v), label)
                            .color(tint)
                            .anchor(anchor),
                    );
                }
            }
        }
        if let Some(s) = marker {
            plot_ui.add(VLine::new("camera", s).color(MARKER).width(2.0));
        }
    })
}

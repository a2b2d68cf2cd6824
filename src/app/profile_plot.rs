//! The area plot of one branch: A(s) (or the circle-equivalent diameter) against s, the
//! lesions marked and labelled with their % stenosis, the camera's s as a vertical line.
//! The explorer's bottom panel and a recording's overlay draw it.

use egui::Color32;
use egui_plot::{Line, Plot, PlotPoints, PlotResponse, Points, Text, VLine};

use crate::analysis::{BranchProfile, Lesion, LesionKind};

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
}

pub const LESION: Color32 = Color32::from_rgb(230, 80, 60);
pub const MARKER: Color32 = Color32::from_rgb(80, 200, 120);
const CURVE: Color32 = Color32::from_rgb(120, 170, 240);

/// A lesion as the plot labels it: "65% area, 41% diameter stenosis", "aneurysm, +60%
/// diameter".
pub fn lesion_label(l: &Lesion) -> String {
    match l.kind {
        LesionKind::Stenosis => format!(
            "{:.0}% area, {:.0}% diameter stenosis",
            100.0 * l.area_stenosis,
            100.0 * l.diameter_stenosis
        ),
        LesionKind::Aneurysm => format!("aneurysm, +{:.0}% diameter", 100.0 * l.dilation),
        LesionKind::Dilation => format!("dilation, +{:.0}% diameter", 100.0 * l.dilation),
    }
}

/// Draws the plot of `profile` into `ui` (`id` keeps its state apart from other plots),
/// with `marker` as the camera's s. `compact` drops the axis labels and the hover readout,
/// for an overlay on a video.
pub fn profile_plot(
    ui: &mut egui::Ui,
    id: &str,
    profile: &BranchProfile,
    quantity: Quantity,
    marker: Option<f64>,
    compact: bool,
) -> PlotResponse<()> {
    let samples: Vec<[f64; 2]> = profile
        .curve
        .samples
        .iter()
        .filter(|s| s.valid)
        .map(|s| [s.s, quantity.of(s.area, s.ce_diameter)])
        .collect();
    let lesions: Vec<(f64, f64, String)> = profile
        .lesions
        .iter()
        .map(|l| {
            let d = 2.0 * (l.area / std::f64::consts::PI).sqrt();
            (l.s, quantity.of(l.area, d), lesion_label(l))
        })
        .collect();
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
        plot.x_axis_label("s (mm)")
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
        plot_ui.line(Line::new("A(s)", PlotPoints::from(samples)).color(CURVE));
        for (s, v, label) in lesions {
            plot_ui.add(
                Points::new(label.clone(), vec![[s, v]])
                    .radius(if compact { 3.0 } else { 5.0 })
                    .color(LESION),
            );
            if !compact {
                plot_ui.text(
                    Text::new(label.clone(), egui_plot::PlotPoint::new(s, v), label)
                        .color(LESION)
                        .anchor(egui::Align2::LEFT_TOP),
                );
            }
        }
        if let Some(s) = marker {
            plot_ui.add(VLine::new("camera", s).color(MARKER).width(2.0));
        }
    })
}

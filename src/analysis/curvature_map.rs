//! Curvature maps: surfaces coloured by their unsigned mean curvature |H|, side by side in
//! one orthographic view, so that where a surface is rough (ribs between knots, rings on a
//! cap, ridges where sections' planes cross) shows at a glance rather than hiding in one
//! average (the AUMC of thesis table 4.1, section 4.3.5.2).
//!
//! The view looks along the axis on which the panels' common bounding box is thinnest, its
//! longest axis up (for a vessel tree, the face on which it spreads most), and every panel is
//! drawn at the same scale and with the same colour scale: |H| from 0 to the larger of the
//! panels' 95th percentiles, viridis, shaded by the facing of each triangle so that the
//! shape reads too. The meshes are rasterised here, by a z-buffer over their triangles:
//! plotters draws charts, not shaded meshes; titles and the colour bar are its text and
//! rectangles on the same pixels.

use std::path::Path;

use anyhow::{Context, Result, bail};
use glam::{DVec2, DVec3};
use plotters::prelude::*;

use super::plot::register_fonts;
use crate::geometry::TriangleMesh;

/// One panel: a title, a surface and |H| (or a signed H) per vertex, 1/mm (NaN where
/// unknown: such vertices are drawn grey).
pub struct CurvaturePanel<'a> {
    pub title: String,
    pub mesh: &'a TriangleMesh,
    pub curvature: &'a [f64],
}

/// Each panel's size in pixels, and the strips above (titles) and below (colour bar).
const PANEL: (u32, u32) = (640, 860);
const TITLE: u32 = 44;
const BAR: u32 = 76;
const BACKGROUND: [u8; 3] = [255, 255, 255];
const UNKNOWN: [u8; 3] = [150, 150, 150];

/// The orthographic view: the direction looked along, and the screen's right and up
/// (right x up points at the viewer, so the picture is not mirrored).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub along: DVec3,
    pub right: DVec3,
    pub up: DVec3,
}

/// The view of `meshes`: along the axis on which their common bounding box is thinnest, up
/// its longest. `None` when they have no vertex.
pub fn view_of(meshes: &[&TriangleMesh]) -> Option<View> {
    let (lo, hi) = meshes
        .iter()
        .flat_map(|m| m.vertices.iter())
        .fold(None, |b: Option<(DVec3, DVec3)>, &p| {
            Some(b.map_or((p, p), |(lo, hi)| (lo.min(p), hi.max(p))))
        })?;
    let size = hi - lo;
    let mut axes = [0, 1, 2];
    axes.sort_by(|&a, &b| size[a].total_cmp(&size[b]));
    let unit = |a: usize| DVec3::AXES[a];
    let (along, up) = (unit(axes[0]), unit(axes[2]));
    Some(View {
        along,
        right: along.cross(up),
        up,
    })
}

/// The scene-frame (LPS) axis `axis` is, by name: "+x (left)" and so on.
fn axis_name(axis: DVec3) -> &'static str {
    match axis.to_array().map(|c| c.round() as i8) {
        [1, 0, 0] => "+x (left)",
        [0, 1, 0] => "+y (posterior)",
        [0, 0, 1] => "+z (superior)",
        _ => "an oblique axis",
    }
}

/// The colour of `k` on the scale 0..`scale` (viridis, clamped), or grey for a NaN.
pub fn colour(k: f64, scale: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    if k.is_nan() {
        return UNKNOWN;
    }
    let t = if scale > 0.0 {
        (k.abs() / scale).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    [0, 1, 2].map(|c| (STOPS[i][c] + f * (STOPS[i + 1][c] - STOPS[i][c])).round() as u8)
}

/// The colour scale of `panels`: the larger of their 95th percentiles of |H| (finite
/// values), 1/mm; `None` when no panel has one above 0.
pub fn colour_scale(panels: &[CurvaturePanel<'_>]) -> Option<f64> {
    panels
        .iter()
        .filter_map(|p| {
            let mut k: Vec<f64> = p
                .curvature
                .iter()
                .filter(|k| k.is_finite())
                .map(|k| k.abs())
                .collect();
            k.sort_by(f64::total_cmp);
            k.get(k.len() * 95 / 100).copied()
        })
        .fold(None, |m: Option<f64>, k| Some(m.map_or(k, |m| m.max(k))))
        .filter(|&k| k > 0.0)
}

/// `mesh` seen in `view`, RGB rows top to bottom, `size` pixels, world point `centre` at the
/// image's centre and `scale` pixels per mm: each pixel the colour of the nearest triangle
/// there ([`colour`] of |H| interpolated across it, on `colour_scale`), dimmed by how much
/// the triangle faces away from the viewer.
pub fn rasterise(
    panel: &CurvaturePanel<'_>,
    view: View,
    (centre, scale): (DVec3, f64),
    colour_scale: f64,
    size: (u32, u32),
) -> Vec<[u8; 3]> {
    let (w, h) = (size.0 as usize, size.1 as usize);
    let mut pixels = vec![BACKGROUND; w * h];
    let mut depth = vec![f64::INFINITY; w * h];
    let screen = |p: DVec3| {
        let d = p - centre;
        (
            DVec2::new(
                0.5 * w as f64 + d.dot(view.right) * scale,
                0.5 * h as f64 - d.dot(view.up) * scale,
            ),
            d.dot(view.along),
        )
    };
    let mesh = panel.mesh;
    for t in &mesh.triangles {
        let Some(corners) = t
            .iter()
            .map(|&i| mesh.vertices.get(i as usize).copied())
            .collect::<Option<Vec<DVec3>>>()
        else {
            continue;
        };
        let k: Vec<f64> = t
            .iter()
            .map(|&i| panel.curvature.get(i as usize).copied().unwrap_or(f64::NAN))
            .collect();
        let normal = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
        let Some(normal) = normal.try_normalize() else {
            continue;
        };
        let shade = 0.3 + 0.7 * normal.dot(view.along).abs();
        let projected: Vec<(DVec2, f64)> = corners.iter().map(|&p| screen(p)).collect();
        let [a, b, c] = [projected[0].0, projected[1].0, projected[2].0];
        let area = (b - a).perp_dot(c - a);
        if area.abs() < 1e-12 {
            continue;
        }
        let lo = a.min(b).min(c).max(DVec2::ZERO);
        let hi = a
            .max(b)
            .max(c)
            .min(DVec2::new(w as f64 - 1.0, h as f64 - 1.0));
        for y in lo.y.ceil() as usize..=hi.y.floor().max(-1.0) as usize {
            for x in lo.x.ceil() as usize..=hi.x.floor().max(-1.0) as usize {
                let p = DVec2::new(x as f64, y as f64);
                let weights = [
                    (c - b).perp_dot(p - b) / area,
                    (a - c).perp_dot(p - c) / area,
                    (b - a).perp_dot(p - a) / area,
                ];
                if weights.iter().any(|&l| l < 0.0) {
                    continue;
                }
                let z: f64 = (0..3).map(|i| weights[i] * projected[i].1).sum();
                let o = y * w + x;
                if z >= depth[o] {
                    continue;
                }
                depth[o] = z;
                let value: f64 = (0..3).map(|i| weights[i] * k[i]).sum();
                pixels[o] = colour(value, colour_scale).map(|c| (f64::from(c) * shade) as u8);
            }
        }
    }
    pixels
}

/// Writes the curvature map of `panels` to `path` (PNG), atomically: the panels side by
/// side in [`view_of`] their meshes, each titled, over one colour bar of |H|, 1/mm.
pub fn plot_curvature_map(panels: &[CurvaturePanel<'_>], path: &Path) -> Result<()> {
    let meshes: Vec<&TriangleMesh> = panels.iter().map(|p| p.mesh).collect();
    let Some(view) = view_of(&meshes) else {
        bail!("no surface to draw");
    };
    let Some(scale) = colour_scale(panels) else {
        bail!("no curvature to draw");
    };
    register_fonts()?;
    let (lo, hi) = meshes
        .iter()
        .flat_map(|m| m.vertices.iter())
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let centre = 0.5 * (lo + hi);
    let extent = |axis: DVec3| (hi - lo).abs().dot(axis.abs()).max(1e-9);
    let pixels_per_mm = (0.92 * f64::from(PANEL.0) / extent(view.right))
        .min(0.92 * f64::from(PANEL.1) / extent(view.up));
    let width = PANEL.0 * panels.len() as u32;
    let height = TITLE + PANEL.1 + BAR;
    let mut rgb = vec![255u8; (width * height * 3) as usize];
    for (n, panel) in panels.iter().enumerate() {
        let image = rasterise(panel, view, (centre, pixels_per_mm), scale, PANEL);
        for (o, pixel) in image.iter().enumerate() {
            let (x, y) = (
                o as u32 % PANEL.0 + n as u32 * PANEL.0,
                o as u32 / PANEL.0 + TITLE,
            );
            let at = ((y * width + x) * 3) as usize;
            rgb[at..at + 3].copy_from_slice(pixel);
        }
    }
    annotate(&mut rgb, (width, height), panels, view, scale).context("drawing the map's text")?;
    let rgba: Vec<u8> = rgb
        .chunks(3)
        .flat_map(|c| [c[0], c[1], c[2], 255])
        .collect();
    crate::io::png::save_png(path, width, height, &rgba)
        .with_context(|| format!("writing {}", path.display()))
}

/// The titles above the panels and the colour bar below them, drawn onto `rgb`.
fn annotate(
    rgb: &mut [u8],
    size: (u32, u32),
    panels: &[CurvaturePanel<'_>],
    view: View,
    scale: f64,
) -> Result<()> {
    let root = BitMapBackend::with_buffer(rgb, size).into_drawing_area();
    let font = ("sans-serif", 22).into_font().color(&BLACK);
    for (n, panel) in panels.iter().enumerate() {
        let x = n as i32 * PANEL.0 as i32 + 16;
        root.draw(&Text::new(panel.title.as_str(), (x, 12), font.clone()))?;
    }
    let (left, right) = (40, size.0 as i32 - 40);
    let top = (TITLE + PANEL.1) as i32 + 8;
    let steps = 256;
    for i in 0..steps {
        let t = i as f64 / (steps - 1) as f64;
        let [r, g, b] = colour(t * scale, scale);
        let x0 = left + (right - left) * i / steps;
        let x1 = left + (right - left) * (i + 1) / steps;
        root.draw(&Rectangle::new(
            [(x0, top), (x1, top + 22)],
            RGBColor(r, g, b).filled(),
        ))?;
    }
    let label = ("sans-serif", 18).into_font().color(&BLACK);
    for i in 0..=4 {
        let x = left + (right - left) * i / 4;
        let text = format!("{:.3}", scale * f64::from(i) / 4.0);
        root.draw(&Text::new(text, (x - 20, top + 28), label.clone()))?;
    }
    let caption = format!(
        "|H|, 1/mm (the top of the scale: the larger 95th percentile); seen along {}, {} up",
        axis_name(view.along),
        axis_name(view.up)
    );
    root.draw(&Text::new(caption, (left, top + 48), label))?;
    root.present()?;
    Ok(())
}

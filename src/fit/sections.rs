//! From knots (a frame on the skeleton and the lumen's contour in its plane) to a branch's
//! format-1 sections, each polygon fitted so that the branch field's F = 0 curve in the
//! knot's plane passes through the contour, with the neighbouring sections blended in
//! (field-math.md section 5). Phantoms give designed contours; reconstruction, contours found
//! in images.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::polygon::{FitError, FittedPolygon, SectionFit, fit_polygon_closest};
use crate::field::{Kernel, VesselField, psp_weight, section_field};
use crate::geometry::Frame;
use crate::scene::{Branch, Field, Scene, Section};

/// One knot of a branch: where its section sits and the contour its F = 0 curve must meet.
pub struct Knot {
    pub s: f64,
    pub frame: Frame,
    /// The lumen's boundary in the knot's plane, (u, v) along (normal, binormal), dense.
    pub contour: Vec<DVec2>,
    pub fit: SectionFit,
    /// The interval (a, b) along the tangent its section's weight covers, mm, a < 0 < b;
    /// `None` for the layout's uniform (-spacing / 2, spacing / 2). Knots at uneven places
    /// (contours drawn by hand) reach halfway to each neighbour.
    pub extent: Option<(f64, f64)>,
}

/// How knots at a uniform spacing become sections.
#[derive(Clone, Copy, Debug)]
pub struct Layout {
    pub field: Field,
    /// Knot spacing along the branch, mm: extents (-d/2, d/2) abut, a partition of unity.
    /// Knots with an extent of their own ([`Knot::extent`]) do not use it.
    pub spacing: f64,
    /// Falloff delta_t as a fraction of the spacing; a knot with its own extent (a, b) falls
    /// off over this fraction of 2 min(-a, b), twice its nearer half-extent.
    pub falloff: f64,
    /// Whether a fit that does not converge is an error (designed contours: the phantoms)
    /// or keeps the closest polygon ([`fit_polygon_closest`]: contours from images).
    pub strict: bool,
}

impl Layout {
    /// How far past a branch's end knot its F = 0 crosses the axis where the section field
    /// is 1: the tip of the cap the PSP weight's falloff closes the vessel with
    /// (field-math.md sections 2 and 5: the end section's weight falls to the level h there),
    /// mm. A free end's last knot sits this far before where the lumen ends.
    pub fn cap_reach(&self, kernel: &Kernel) -> f64 {
        let extent = (-0.5 * self.spacing, 0.5 * self.spacing);
        let falloff = self.falloff * self.spacing;
        let weight = |t: f64| psp_weight(kernel, extent, falloff, t);
        let (mut inside, mut outside) = (0.0, 0.5 * self.spacing + falloff);
        if weight(inside) < self.field.level {
            return 0.0;
        }
        for _ in 0..60 {
            let mid = 0.5 * (inside + outside);
            if weight(mid) >= self.field.level {
                inside = mid;
            } else {
                outside = mid;
            }
        }
        inside
    }
}

impl Knot {
    /// A knot whose polygon gets one vertex per `edge` smoothing lengths of contour (16 to
    /// 64), fitted to 1e-5 mm with `kernel` and `level`.
    pub fn new(
        frame: Frame,
        s: f64,
        contour: Vec<DVec2>,
        smoothing: f64,
        edge: f64,
        kernel: &Kernel,
        level: f64,
    ) -> Knot {
        let perimeter = crate::geometry::polygon::perimeter(&contour);
        let vertices = ((perimeter / (edge * smoothing)).ceil() as usize).clamp(16, 64);
        Knot {
            s,
            frame,
            contour,
            fit: SectionFit {
                kernel: kernel.clone(),
                level,
                smoothing,
                vertices,
                tolerance: 1e-5,
            },
            extent: None,
        }
    }

    fn section(&self, polygon: Vec<DVec2>, layout: &Layout) -> Section {
        let extent = self
            .extent
            .unwrap_or((-0.5 * layout.spacing, 0.5 * layout.spacing));
        Section {
            s: self.s,
            center: self.frame.point.into(),
            tangent: self.frame.tangent.into(),
            normal: self.frame.normal.into(),
            polygon: polygon.into_iter().map(Into::into).collect(),
            smoothing: self.fit.smoothing,
            extent,
            falloff: layout.falloff * 2.0 * (-extent.0).min(extent.1),
        }
    }

    /// The world point of (u, v) in this knot's plane.
    fn at(&self, q: DVec2) -> DVec3 {
        self.frame.point + self.frame.normal * q.x + self.frame.binormal() * q.y
    }
}

/// `knot`'s polygon fitted over `background` with `weight` (see [`fit_polygon_closest`]);
/// under a strict layout a fit that does not converge is an error at the knot's s.
fn fit(
    knot: &Knot,
    layout: &Layout,
    weight: f64,
    background: impl Fn(DVec2) -> f64,
) -> Result<FittedPolygon, (f64, FitError)> {
    let fitted = fit_polygon_closest(&knot.contour, &knot.fit, weight, background)
        .map_err(|e| (knot.s, e))?;
    if layout.strict && fitted.max_error > knot.fit.tolerance {
        return Err((knot.s, FitError::NoConvergence(fitted.max_error)));
    }
    Ok(fitted)
}

/// Most in-place refitting sweeps over a branch.
const MAX_SWEEPS: usize = 12;
/// Sweeps stop once no vertex moved more than this, mm.
const SWEEP_TOLERANCE: f64 = 1e-4;

/// The sections of one branch's `knots`: each polygon first fitted alone, then refitted in
/// place (Jacobi sweeps, at most 12, until no vertex moves 1e-4 mm) with its neighbours'
/// current terms as the background, so that the blended branch field, not the section
/// alone, is zero on the contour in the knot's plane. A failed fit gives its knot's s (under
/// a layout that is not strict, only invalid contours fail).
pub fn fit_sections(knots: &[Knot], layout: &Layout) -> Result<Vec<Section>, (f64, FitError)> {
    let mut sections: Vec<Section> = knots
        .par_iter()
        .map(|k| {
            let fitted = fit(k, layout, 1.0, |_| 0.0)?;
            Ok(k.section(fitted.polygon, layout))
        })
        .collect::<Result<_, _>>()?;
    for _ in 0..MAX_SWEEPS {
        let (next, moved) = sweep(knots, &sections, layout)?;
        sections = next;
        if moved < SWEEP_TOLERANCE {
            break;
        }
    }
    Ok(sections)
}

/// One Jacobi sweep: every section refitted against the others' current terms. Returns the
/// new sections and the largest vertex move.
fn sweep(
    knots: &[Knot],
    sections: &[Section],
    layout: &Layout,
) -> Result<(Vec<Section>, f64), (f64, FitError)> {
    let scene = Scene {
        format: 1,
        name: String::new(),
        field: layout.field,
        branches: vec![Branch {
            name: String::new(),
            parent: None,
            centerline: Vec::new(),
            sections: sections.to_vec(),
        }],
        camera: None,
        notes: None,
    };
    let field = VesselField::new(&scene).map_err(|_| (0.0, FitError::BadParameters))?;
    let kernel = field.kernel();
    let level = field.level();
    let refitted: Vec<(Section, f64)> = knots
        .par_iter()
        .zip(sections)
        .map(|(k, old)| {
            let own: Vec<DVec2> = old.polygon.iter().map(|&v| DVec2::from(v)).collect();
            let weight = psp_weight(kernel, old.extent, old.falloff, 0.0);
            let background = |q: DVec2| {
                field.branch_value(0, k.at(q)) + level
                    - weight * section_field(kernel, &own, old.smoothing, q)
            };
            let fitted = fit(k, layout, weight, background)?;
            let moved = fitted
                .polygon
                .iter()
                .zip(&own)
                .map(|(a, b)| a.distance(*b))
                .fold(0.0, f64::max);
            Ok((k.section(fitted.polygon, layout), moved))
        })
        .collect::<Result<_, _>>()?;
    let moved = refitted.iter().map(|(_, m)| *m).fold(0.0, f64::max);
    Ok((refitted.into_iter().map(|(s, _)| s).collect(), moved))
}

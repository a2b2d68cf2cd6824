//! From a designed vessel to a format-1 scene: knots along each centreline, rotation-
//! minimising frames, and a fitted polygon per section whose F = 0 curve lies on the
//! designed lumen.

use glam::DVec3;

use crate::field::Kernel;
use crate::fit::{FitError, Knot, Layout, fit_sections};
use crate::geometry::{Centerline, CenterlineError, any_normal, rotation_minimising_frames};
use crate::scene::{Branch, CameraStart, Field, Scene};

use super::Lumen;

/// One designed branch: a centreline and the lumen at each arc length along it.
pub struct BranchDesign {
    pub name: String,
    pub parent: Option<usize>,
    /// Points of the designed centreline, dense enough (about 1 mm apart) that the scene's
    /// interpolating spline through them is the designed curve.
    pub path: Vec<DVec3>,
    /// The lumen at arc length s along the spline through `path`.
    pub lumen: Box<dyn Fn(f64) -> Lumen + Send + Sync>,
}

/// A designed vessel model with known ground truth.
pub struct Design {
    pub name: String,
    /// What the phantom is, for the scene's `notes`.
    pub description: String,
    pub branches: Vec<BranchDesign>,
}

/// How designs become sections.
#[derive(Clone, Copy, Debug)]
pub struct Sampling {
    /// Knot spacing as a fraction of the smallest lumen feature along the branch
    /// (thesis: half the local radius).
    pub spacing: f64,
    /// Section smoothing delta_i as a fraction of the local lumen feature.
    pub smoothing: f64,
    /// Falloff delta_t as a fraction of the knot spacing. 0.9 makes the blend of sections
    /// reproduce a linearly varying lumen almost exactly, where a short falloff steps from
    /// knot to knot; the in-place fit removes the blur it adds at knots (figures:
    /// docs/reconstruction.md, "Section falloff").
    pub falloff: f64,
    /// Polygon edge length as a multiple of the smoothing.
    pub edge: f64,
    /// Largest move of the lumen boundary between neighbouring knots, as a fraction of the
    /// smoothing.
    pub change: f64,
}

impl Default for Sampling {
    fn default() -> Sampling {
        Sampling {
            spacing: 0.5,
            smoothing: 0.15,
            falloff: 0.9,
            edge: 1.5,
            change: 0.5,
        }
    }
}

/// The field parameters of every phantom: m = 2, h = 0.45 (the thesis's level), and a
/// smooth union over 0.2.
pub const PHANTOM_FIELD: Field = Field {
    smoothness: 2,
    level: 0.45,
    blend: 0.2,
};

#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error("branch {branch} \"{name}\": centreline: {source}")]
    Centerline {
        branch: usize,
        name: String,
        source: CenterlineError,
    },
    #[error("branch {branch} \"{name}\", section at s = {s:.3} mm: {source}")]
    Fit {
        branch: usize,
        name: String,
        s: f64,
        source: FitError,
    },
}

/// Step of the probes that find the spacing, mm.
const PROBE_STEP: f64 = 0.05;

/// The knot spacing of one branch: `sampling.spacing` of its smallest lumen feature, and
/// small enough that between neighbouring knots no boundary point moves more than
/// `sampling.change` of the local smoothing. Blending two sections whose walls lie further
/// apart than a fraction of the kernel width does not interpolate them: the level curve
/// then steps instead of gliding between them.
fn knot_spacing(lumen: &dyn Fn(f64) -> Lumen, length: f64, sampling: &Sampling) -> f64 {
    let probes = (length / PROBE_STEP).ceil() as usize;
    let at = |i: usize| lumen(length * i as f64 / probes as f64);
    let mut spacing = f64::INFINITY;
    for i in 0..=probes {
        let here = at(i);
        spacing = spacing.min(sampling.spacing * here.feature());
        if i < probes {
            let rate = here.displacement(&at(i + 1)) / (length / probes as f64);
            let smoothing = sampling.smoothing * here.feature();
            if rate > 0.0 {
                spacing = spacing.min(sampling.change * smoothing / rate);
            }
        }
    }
    spacing.min(length)
}

/// A generated scene and its truth: the designed area at arc lengths along each branch.
pub struct Phantom {
    pub scene: Scene,
    /// (branch, s, true area mm^2).
    pub truth: Vec<(usize, f64, f64)>,
}

impl Phantom {
    /// `copies` of this phantom side by side along x, 5 mm apart beyond its box, as one scene
    /// of `copies` times the branches and sections: the large scenes that loading and baking
    /// are measured on. Copy k's branches are named `NAME-k` (k from 1), its parents and truth
    /// rows shifted to its own branches; the start camera is the first copy's.
    pub fn tiled(&self, copies: usize) -> Phantom {
        let points = self.scene.branches.iter().flat_map(|b| &b.centerline);
        let (lo, hi) = points.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[0]), hi.max(p[0]))
        });
        let radius = self
            .scene
            .branches
            .iter()
            .flat_map(|b| &b.sections)
            .flat_map(|s| &s.polygon)
            .map(|v| v[0].hypot(v[1]))
            .fold(0.0, f64::max);
        let pitch = (hi - lo).max(0.0) + 2.0 * radius + 5.0;
        let count = self.scene.branches.len();
        let mut scene = self.scene.clone();
        scene.branches.clear();
        let mut truth = Vec::with_capacity(self.truth.len() * copies);
        for k in 0..copies {
            let dx = pitch * k as f64;
            let shift = |p: [f64; 3]| [p[0] + dx, p[1], p[2]];
            scene.branches.extend(self.scene.branches.iter().map(|b| {
                let mut b = b.clone();
                b.name = format!("{}-{}", b.name, k + 1);
                b.parent = b.parent.map(|p| p + k * count);
                b.centerline = b.centerline.iter().map(|&p| shift(p)).collect();
                for s in &mut b.sections {
                    s.center = shift(s.center);
                }
                b
            }));
            truth.extend(self.truth.iter().map(|&(b, s, a)| (b + k * count, s, a)));
        }
        scene.name = format!("{}-x{copies}", self.scene.name);
        Phantom { scene, truth }
    }
}

/// Spacing of the truth table, mm.
pub const TRUTH_STEP: f64 = 0.25;

/// Builds the scene of `design`.
///
/// Knots are spaced uniformly along each branch, at `sampling.spacing` of the smallest lumen
/// feature on that branch, so that abutting extents (-d/2, d/2) with one falloff make the
/// weights a partition of unity (field-math.md section 2) along the whole branch.
pub fn build(design: &Design, sampling: &Sampling) -> Result<Phantom, BuildError> {
    let kernel = Kernel::new(PHANTOM_FIELD.smoothness).expect("phantom smoothness is valid");
    let mut branches = Vec::new();
    let mut truth = Vec::new();
    for (b, bd) in design.branches.iter().enumerate() {
        let centerline = Centerline::new(&bd.path).map_err(|source| BuildError::Centerline {
            branch: b,
            name: bd.name.clone(),
            source,
        })?;
        let length = centerline.length();
        let knots = ((length / knot_spacing(&*bd.lumen, length, sampling)).ceil() as usize).max(1);
        let d = length / knots as f64;
        let s_knots: Vec<f64> = (0..=knots).map(|i| d * i as f64).collect();
        let t0 = centerline.tangent(0.0);
        let frames = rotation_minimising_frames(&centerline, &s_knots, any_normal(t0));
        let knots: Vec<Knot> = frames
            .iter()
            .zip(&s_knots)
            .map(|(frame, &s)| {
                let lumen = (bd.lumen)(s);
                let smoothing = sampling.smoothing * lumen.feature();
                let contour = lumen.contour(2000);
                Knot::new(
                    *frame,
                    s,
                    contour,
                    smoothing,
                    sampling.edge,
                    &kernel,
                    PHANTOM_FIELD.level,
                )
            })
            .collect();
        let layout = Layout {
            field: PHANTOM_FIELD,
            spacing: d,
            falloff: sampling.falloff,
            strict: true,
        };
        let sections = fit_sections(&knots, &layout).map_err(|(s, source)| BuildError::Fit {
            branch: b,
            name: bd.name.clone(),
            s,
            source,
        })?;
        let steps = (length / TRUTH_STEP).floor() as usize;
        truth.extend((0..=steps).map(|i| {
            let s = TRUTH_STEP * i as f64;
            (b, s, (bd.lumen)(s).area())
        }));
        branches.push(Branch {
            name: bd.name.clone(),
            parent: bd.parent,
            centerline: bd.path.iter().map(|&p| p.into()).collect(),
            sections,
        });
    }
    let camera = branches.first().and_then(|b| {
        let first = b.sections.first()?;
        let c = DVec3::from(first.center);
        let t = DVec3::from(first.tangent);
        let start = 2.0 * (first.extent.1 - first.extent.0);
        Some(CameraStart {
            position: (c + t * start).into(),
            look_at: (c + t * (start + 10.0)).into(),
        })
    });
    let scene = Scene {
        format: 1,
        name: design.name.clone(),
        field: PHANTOM_FIELD,
        branches,
        camera,
        notes: Some(format!(
            "Phantom generated by `angioscope generate {}`. {} Knots uniform along each branch, \
             at most {} of its smallest lumen radius apart and close enough that the wall moves \
             at most {} of the smoothing between knots; smoothing {} of the local radius, \
             falloff {} of the spacing; each polygon fitted in place, with its neighbours \
             blended in, so that the F = 0 curve in its plane passes through the designed \
             contour. True area per branch and s: {}.truth.csv beside this file.",
            design.name,
            design.description,
            sampling.spacing,
            sampling.change,
            sampling.smoothing,
            sampling.falloff,
            design.name
        )),
    };
    Ok(Phantom { scene, truth })
}

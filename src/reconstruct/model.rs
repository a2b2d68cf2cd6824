//! From a signed distance map to a format-1 scene (thesis chapter 4): the skeleton
//! ([`super::skeleton`]: the probing sphere's, or centrelines given, [`super::centerlines`]
//! and [`model_on_centerlines`]), each branch's centreline ([`super::centerline`]), knots
//! along it, the lumen's contour in each knot's normal plane ([`super::contour`]) and a
//! polygon fitted in place through it ([`crate::fit::sections`]).

use std::f64::consts::TAU;

use glam::DVec3;
use rayon::prelude::*;

use super::DistanceAt;
use super::centerline::{SkeletonBranch, Smoothing, given_centerline, probed_centerline};
use super::contour::whole_contour;
use super::partial_volume::{
    EdgeSamples, axial_shapes, edge_offset, edge_spread, equivalent_radius, moved, quadratic_at,
};
use super::probe::{ProbeOptions, ProbedBranch};
use super::skeleton::{SkeletonError, probed_tree};
use crate::field::Kernel;
use crate::fit::{Knot, Layout, fit_sections};
use crate::geometry::polygon::signed_area;
use crate::geometry::{Centerline, any_normal, rotation_minimising_frames};
use crate::scene::{Branch, CameraStart, Field, Place, Scene, SceneError};
use crate::volume::Volume;

/// How a distance map becomes a scene.
#[derive(Clone, Copy, Debug)]
pub struct ModelOptions {
    /// The probe's seed, world mm; `None`: the voxel deepest inside.
    pub seed: Option<DVec3>,
    pub probe: ProbeOptions,
    pub smoothing: Smoothing,
    /// Knots at most this fraction of the branch's radius apart (thesis: half the local
    /// radius), and closer where the centreline bends (at most `bend` radians between
    /// knots), but never closer than the image's largest voxel side.
    pub spacing: f64,
    pub bend: f64,
    /// ... and where the lumen changes, at most this fraction of the smoothing of wall
    /// movement between knots.
    pub change: f64,
    /// Section smoothing delta_i as a fraction of the local radius.
    pub section_smoothing: f64,
    /// Polygon edge length as a multiple of the smoothing.
    pub edge: f64,
    /// Falloff delta_t as a fraction of the knot spacing.
    pub falloff: f64,
    pub field: Field,
}

impl ModelOptions {
    /// The project's values for an image whose smallest voxel side is `voxel` mm.
    pub fn for_voxel(voxel: f64) -> ModelOptions {
        ModelOptions {
            seed: None,
            probe: ProbeOptions::for_voxel(voxel),
            smoothing: Smoothing {
                fraction: 1.0,
                straightening: 3,
                depth_loss: 0.3,
            },
            spacing: 0.5,
            bend: 0.1,
            change: 0.5,
            section_smoothing: 0.15,
            edge: 1.5,
            falloff: 0.9,
            field: Field {
                smoothness: 2,
                level: 0.45,
                blend: 0.2,
            },
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Skeleton(#[from] SkeletonError),
    #[error("the field's smoothness m = {0} is not 1, 2, 3 or 4")]
    Smoothness(u32),
    #[error("branch {branch}: its centreline cannot be built: {why}")]
    Centerline { branch: usize, why: String },
    #[error("branch {branch}, section at s = {s:.2} mm: {why}")]
    Fit { branch: usize, s: f64, why: String },
    /// The scene built fails its reader's checks where no section can be left out.
    #[error("the reconstructed scene is not valid: {0}")]
    Invalid(String),
}

/// What the reconstruction found, beyond the scene: per branch, its length, radius range and
/// how many knots had no contour (a circle of the inscribed radius stood in).
#[derive(Clone, Debug, PartialEq)]
pub struct BranchReport {
    pub length: f64,
    pub radius: (f64, f64),
    pub knots: usize,
    pub without_contour: usize,
}

/// A reconstruction: the scene, per branch what was found, and the partial-volume
/// correction where the segmentation was fractional.
#[derive(Clone, Debug)]
pub struct Model {
    pub scene: Scene,
    pub branches: Vec<BranchReport>,
    pub partial_volume: Option<PartialVolume>,
    /// Sections left out because the scene's reader refuses them, with why.
    pub left_out: Vec<LeftOut>,
}

/// The refinement of a fractional segmentation's contours ([`super::partial_volume`]): the
/// edge's spread σ, mm, the knots it was fitted on, and the median and largest offsets of
/// the contours, mm (positive outward).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PartialVolume {
    pub spread: f64,
    pub knots: usize,
    pub median_offset: f64,
    pub largest_offset: f64,
}

/// Width of the band either side of a contour whose voxels its edge is fitted to, in voxels
/// (the largest side): a blur of up to a voxel fades within it.
pub const EDGE_BAND: f64 = 2.0;

/// Knots whose fits set a knot's move: those within this many voxels (the largest side)
/// along the branch, through which the quadratic of their moved walls' radii is fitted
/// (or, without two on each side, the median of their offsets taken); their noise and the
/// grid's phase under their planes differ, the lumen's size changes more slowly (figures:
/// docs/reconstruction.md, "Edge fit").
pub const EDGE_WINDOW: f64 = 3.0;

/// The scene of the vessel tree in `distance` (signed distance, mm, positive inside), named
/// `name`, its skeleton found by the probing sphere. `fractions`, the fractional
/// segmentation `distance` was made from (same grid), if it was: the contours are refined by
/// fitting its edge ([`super::partial_volume`]), and [`Model::partial_volume`] says by how
/// much. The scene has no notes: [`super::notes::scene_notes`] writes them.
/// `progress(done, total)` counts branches.
pub fn model(
    distance: &Volume,
    fractions: Option<&Volume>,
    name: &str,
    options: &ModelOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Model, ModelError> {
    let voxel = distance.spacing.min_element();
    let d = |p: DVec3| distance.sample(p);
    let cubic = |p: DVec3| distance.sample_cubic(p);
    let skeleton = probed_tree(distance, options.seed, &options.probe)?
        .iter()
        .map(|probe| {
            probed_centerline(
                &d,
                &cubic,
                probe,
                &options.smoothing,
                voxel,
                options.probe.min_radius,
            )
        })
        .collect();
    model_on(distance, fractions, skeleton, name, options, progress)
}

/// As [`model`], along the skeleton `given` (centrelines another tool computed, as
/// [`super::centerlines::skeleton_tree`] makes them a tree), each branch's centreline as
/// [`given_centerline`] makes it.
pub fn model_on_centerlines(
    distance: &Volume,
    fractions: Option<&Volume>,
    given: &[ProbedBranch],
    name: &str,
    options: &ModelOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Model, ModelError> {
    let step = distance.spacing.min_element().max(0.5);
    let d = |p: DVec3| distance.sample(p);
    let skeleton = given
        .iter()
        .map(|b| {
            given_centerline(
                &d,
                b,
                options.smoothing.fraction,
                step,
                options.probe.min_radius,
            )
        })
        .collect();
    model_on(distance, fractions, skeleton, name, options, progress)
}

/// The scene along `skeleton` ([`model`]'s contract).
fn model_on(
    distance: &Volume,
    fractions: Option<&Volume>,
    skeleton: Vec<SkeletonBranch>,
    name: &str,
    options: &ModelOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Model, ModelError> {
    // Sections read D by cubic convolution: trilinear interpolation of a distance map, concave
    // across a convex lumen, would shrink every contour by about h^2 / 8R (1.4% of the area
    // of a 3 mm lumen at 0.5 mm voxels). The probe only seeks D's maxima; trilinear serves it.
    let cubic = |p: DVec3| distance.sample_cubic(p);
    let kernel = Kernel::new(options.field.smoothness)
        .ok_or(ModelError::Smoothness(options.field.smoothness))?;
    // Every centreline point with D there: how near each branch's neighbours' lumens come.
    let axes: Vec<Vec<(DVec3, f64)>> = skeleton
        .iter()
        .map(|branch| {
            let depth = |p: DVec3| cubic(p).unwrap_or(0.0).max(0.0);
            branch.line.iter().map(|&p| (p, depth(p))).collect()
        })
        .collect();
    let mut planned = Vec::new();
    for (b, branch) in skeleton.iter().enumerate() {
        progress(b, skeleton.len());
        let neighbours: Vec<(DVec3, f64)> = axes
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != b)
            .flat_map(|(_, axis)| axis.iter().copied())
            .collect();
        planned.push(branch_knots(
            &cubic,
            branch,
            b,
            distance.spacing,
            &kernel,
            options,
            &neighbours,
        )?);
    }
    let partial_volume = fractions.and_then(|fractions| refine_edges(fractions, &mut planned));
    let branches = fit_branches(&planned, &skeleton)?;
    progress(skeleton.len(), skeleton.len());
    let reports: Vec<BranchReport> = planned.into_iter().map(|plan| plan.report).collect();
    let camera = camera(&branches, &reports);
    let mut scene = Scene {
        format: 1,
        name: name.into(),
        field: options.field,
        branches,
        camera,
        notes: None,
    };
    let left_out = leave_out_invalid_sections(&mut scene)?;
    Ok(Model {
        scene,
        branches: reports,
        partial_volume,
        left_out,
    })
}

/// A section the reconstruction built and left out, because the scene's reader refuses it.
#[derive(Clone, Debug, PartialEq)]
pub struct LeftOut {
    pub branch: usize,
    pub branch_name: String,
    /// Its arc length along the branch, mm.
    pub s: f64,
    /// What the reader says of it.
    pub why: String,
}

impl std::fmt::Display for LeftOut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "branch {} \"{}\", the section at s = {:.2} mm ({})",
            self.branch, self.branch_name, self.s, self.why
        )
    }
}

/// Makes `scene` one that its reader accepts, so that what `reconstruct` writes `check`
/// passes: the scene is written and read back exactly as a file would be
/// ([`crate::scene::parse_scene`]), and each section the reader refuses (a polygon the fit
/// left crossing itself, say) is left out, one at a time, until none is. A refusal that is
/// not a section's, or would leave a branch without sections, is an error; so is a scene
/// that still fails after every section has had its turn.
fn leave_out_invalid_sections(scene: &mut Scene) -> Result<Vec<LeftOut>, ModelError> {
    let mut left_out = Vec::new();
    let total = scene.section_count();
    for _ in 0..=total {
        let failure = match crate::scene::parse_scene(&crate::scene::write_scene(scene), "") {
            Ok(loaded) => {
                *scene = loaded.scene;
                return Ok(left_out);
            }
            Err(e) => e,
        };
        match failure {
            SceneError::Invalid {
                place:
                    Place::Section {
                        branch,
                        branch_name,
                        index,
                        s,
                    },
                problem,
                ..
            } if scene.branches[branch].sections.len() > 1 => {
                scene.branches[branch].sections.remove(index);
                left_out.push(LeftOut {
                    branch,
                    branch_name,
                    s,
                    why: problem,
                });
            }
            SceneError::Invalid { place, problem, .. } => {
                return Err(ModelError::Invalid(format!("{place}: {problem}")));
            }
            other => return Err(ModelError::Invalid(other.to_string())),
        }
    }
    Err(ModelError::Invalid(format!(
        "the scene still fails its reader's checks after {} sections were left out",
        left_out.len()
    )))
}

/// A knot whose edge [`refine_edges`] fitted: its s along the branch, the offset that fits
/// its contour to the blurred edge, and its wall's equivalent radius once moved by it, mm.
struct FittedKnot {
    s: f64,
    offset: f64,
    wall: f64,
}

/// Moves every knot's contour in `planned` onto the wall `fractions` shows
/// ([`super::partial_volume`]): the edge's spread fitted over the knots whose lumen stands
/// clear and each of those knots' offset fitted. A clear knot is then moved so that its
/// wall's equivalent radius is the least-squares quadratic's, at its s, through the moved
/// walls of the fitted knots within [`EDGE_WINDOW`] ([`quadratic_at`]); any other knot,
/// or one without two fitted knots either side, by the median offset of the fitted knots
/// within the window (the nearest one's where none is). The median offset alone leaves each
/// contour its own error: knots a fraction of a voxel apart see the grid at different
/// phases under their planes and scatter about the wall, while the lumen's size follows
/// the quadratic (figures: docs/reconstruction.md, "Edge fit"). Each knot's voxels are
/// measured to the loft of its branch's clear knots' contours ([`EdgeSamples::new`]).
/// `None`, and nothing moved, where no knot's edge can be fitted.
fn refine_edges(fractions: &Volume, planned: &mut [Plan]) -> Option<PartialVolume> {
    let coarsest = fractions.spacing.max_element();
    let (band, most) = (EDGE_BAND * coarsest, coarsest);
    let samples: Vec<Vec<Option<EdgeSamples>>> = planned
        .iter()
        .map(|plan| {
            let s: Vec<f64> = plan.knots.iter().map(|k| k.s).collect();
            let areas: Vec<f64> = plan.knots.iter().map(|k| signed_area(&k.contour)).collect();
            let axial = axial_shapes(&s, &areas, EDGE_WINDOW * coarsest);
            let wall: Vec<_> = plan
                .knots
                .iter()
                .zip(&plan.clear)
                .map(|(k, &clear)| clear.then_some((&k.frame, k.contour.as_slice())))
                .collect();
            (0..plan.knots.len())
                .into_par_iter()
                .zip(axial)
                .map(|(i, axial)| {
                    plan.clear[i].then(|| EdgeSamples::new(fractions, &wall, i, band, axial))
                })
                .collect()
        })
        .collect();
    let clear: Vec<EdgeSamples> = samples.iter().flatten().flatten().cloned().collect();
    let voxel = fractions.spacing.min_element();
    let spread = edge_spread(&clear, (0.1 * voxel, 2.0 * voxel), most)?;
    let mut offsets = Vec::new();
    let window = EDGE_WINDOW * coarsest;
    for (plan, samples) in planned.iter_mut().zip(&samples) {
        let fitted: Vec<FittedKnot> = plan
            .knots
            .iter()
            .zip(samples)
            .filter_map(|(k, x)| {
                let offset = edge_offset(x.as_ref()?, spread, most)?.0;
                let (r, perimeter) = equivalent_radius(&k.contour);
                Some(FittedKnot {
                    s: k.s,
                    offset,
                    wall: r + offset * perimeter / (TAU * r),
                })
            })
            .collect();
        if fitted.is_empty() {
            continue;
        }
        offsets.extend(fitted.iter().map(|f| f.offset));
        let walls: Vec<(f64, f64)> = fitted.iter().map(|f| (f.s, f.wall)).collect();
        for (k, &clear) in plan.knots.iter_mut().zip(&plan.clear) {
            let (r, perimeter) = equivalent_radius(&k.contour);
            let smooth = clear
                .then(|| quadratic_at(&walls, k.s, window))
                .flatten()
                .map(|wall| (wall - r) * TAU * r / perimeter);
            let offset = smooth.unwrap_or_else(|| {
                let mut near: Vec<f64> = fitted
                    .iter()
                    .filter(|f| (f.s - k.s).abs() <= window)
                    .map(|f| f.offset)
                    .collect();
                if near.is_empty() {
                    let nearest = fitted
                        .iter()
                        .min_by(|a, b| (a.s - k.s).abs().total_cmp(&(b.s - k.s).abs()));
                    near.extend(nearest.map(|f| f.offset));
                }
                near.sort_by(f64::total_cmp);
                0.5 * (near[(near.len() - 1) / 2] + near[near.len() / 2])
            });
            k.contour = moved(&k.contour, offset);
        }
    }
    if offsets.is_empty() {
        return None;
    }
    offsets.sort_by(f64::total_cmp);
    Some(PartialVolume {
        spread,
        knots: offsets.len(),
        median_offset: offsets[offsets.len() / 2],
        largest_offset: offsets.iter().fold(0.0, |m: f64, x| m.max(x.abs())),
    })
}

/// Every branch of `planned` fitted ([`fit_sections`]), its centreline `skeleton`'s.
fn fit_branches(planned: &[Plan], skeleton: &[SkeletonBranch]) -> Result<Vec<Branch>, ModelError> {
    planned
        .iter()
        .zip(skeleton)
        .enumerate()
        .map(|(index, (plan, branch))| {
            let sections =
                fit_sections(&plan.knots, &plan.layout).map_err(|(s, e)| ModelError::Fit {
                    branch: index,
                    s,
                    why: e.to_string(),
                })?;
            Ok(Branch {
                name: format!("branch {index}"),
                parent: plan.parent,
                centerline: branch.line.iter().map(|&p| p.into()).collect(),
                sections,
            })
        })
        .collect()
}

/// One branch's knots, before their polygons are fitted: its parent, its knots with their
/// contours and whether each lumen stands clear of every other and of the branch's free ends
/// (a whole contour, no other branch's lumen and no cap within [`EDGE_BAND`] of it),
/// their layout, and the report.
struct Plan {
    parent: Option<usize>,
    knots: Vec<Knot>,
    clear: Vec<bool>,
    layout: Layout,
    report: BranchReport,
}

/// D and the centreline's curvature at one point of a branch's axis.
#[derive(Clone, Copy, Debug, PartialEq)]
struct AxisSample {
    /// Arc length, mm.
    s: f64,
    /// D there, at least a voxel: the inscribed radius.
    radius: f64,
    /// The centreline's curvature there, 1/mm.
    curvature: f64,
}

/// The knots of `branch` (index `index`), from D as `d` reads it in an image of voxel sides
/// `voxels`; `neighbours` are the other branches' centreline points with D there, which bound
/// how far a knot's contour may be sought ([`whole_contour`]).
fn branch_knots(
    d: &DistanceAt<'_>,
    branch: &SkeletonBranch,
    index: usize,
    voxels: DVec3,
    kernel: &Kernel,
    options: &ModelOptions,
    neighbours: &[(DVec3, f64)],
) -> Result<Plan, ModelError> {
    let centerline = &Centerline::new(&branch.line).map_err(|e| ModelError::Centerline {
        branch: index,
        why: e.to_string(),
    })?;
    let (voxel, coarsest) = (voxels.min_element(), voxels.max_element());
    let length = centerline.length();
    let probes = (length / voxel).ceil().max(1.0) as usize;
    let samples: Vec<AxisSample> = (0..=probes)
        .map(|i| {
            let s = length * i as f64 / probes as f64;
            AxisSample {
                s,
                radius: d(centerline.point(s)).unwrap_or(0.0).max(voxel),
                curvature: centerline.curvature_vector(s).length(),
            }
        })
        .collect();
    let interior = interior(&samples, branch.free_ends, length);
    let samples: Vec<AxisSample> = {
        let inner: Vec<_> = samples
            .iter()
            .filter(|x| x.s >= interior.0 && x.s <= interior.1)
            .copied()
            .collect();
        if inner.len() >= 2 { inner } else { samples }
    };
    let mut radii: Vec<f64> = samples.iter().map(|x| x.radius).collect();
    radii.sort_by(f64::total_cmp);
    let spacing = knot_spacing(&samples, &radii, voxels, length, options);
    let (s_knots, step) = knot_places(d, centerline, branch.free_ends, spacing, kernel, options);
    let frames =
        rotation_minimising_frames(centerline, &s_knots, any_normal(centerline.tangent(0.0)));
    let mut without_contour = 0;
    let band = EDGE_BAND * coarsest;
    let (knots, clear): (Vec<Knot>, Vec<bool>) = frames
        .iter()
        .zip(&s_knots)
        .map(|(frame, &s)| {
            let inner = centerline.point(s.clamp(interior.0, interior.1));
            let r = d(inner).unwrap_or(0.0).max(voxel);
            let room = neighbours
                .iter()
                .map(|&(q, depth)| frame.point.distance(q) - depth)
                .fold(f64::INFINITY, f64::min);
            let (contour, clear) = match whole_contour(d, frame, r, voxel, room) {
                Some((contour, clipped)) => {
                    let reach = contour.iter().map(|q| q.length()).fold(0.0, f64::max);
                    let clear = !clipped
                        && room > reach + 2.0 * band
                        && (!branch.free_ends[0] || s > interior.0 + reach + band)
                        && (!branch.free_ends[1] || s < interior.1 - reach - band);
                    (contour, clear)
                }
                None => {
                    without_contour += 1;
                    (circle(r), false)
                }
            };
            let smoothing = options.section_smoothing * r;
            let knot = Knot::new(
                *frame,
                s,
                contour,
                smoothing,
                options.edge,
                kernel,
                options.field.level,
            );
            (knot, clear)
        })
        .unzip();
    let report = BranchReport {
        length,
        radius: (radii[0], radii[radii.len() - 1]),
        knots: knots.len(),
        without_contour,
    };
    Ok(Plan {
        parent: branch.parent,
        knots,
        clear,
        layout: layout(options, step),
        report,
    })
}

/// The stretch of a branch `length` mm long whose D is the vessel's radius: near a free end
/// D is the distance to the end's face instead, so the spacing's statistics, and each knot's
/// radius, come from the interior, a median radius clear of free ends (the middle point where
/// the branch is shorter than that).
fn interior(samples: &[AxisSample], free_ends: [bool; 2], length: f64) -> (f64, f64) {
    let mut all: Vec<f64> = samples.iter().map(|x| x.radius).collect();
    all.sort_by(f64::total_cmp);
    let margin = all[all.len() / 2];
    let range = (
        if free_ends[0] { margin } else { 0.0 },
        if free_ends[1] {
            length - margin
        } else {
            length
        },
    );
    if range.0 < range.1 {
        range
    } else {
        (0.5 * length, 0.5 * length)
    }
}

/// The knots' largest spacing along a branch `length` mm long, from its interior `samples`
/// (their radii sorted, `radii`) in an image of voxel sides `voxels`: [`ModelOptions::spacing`]
/// of the small radius, closer where the centreline bends or the lumen changes, no closer
/// than a voxel.
fn knot_spacing(
    samples: &[AxisSample],
    radii: &[f64],
    voxels: DVec3,
    length: f64,
    options: &ModelOptions,
) -> f64 {
    let (voxel, coarsest) = (voxels.min_element(), voxels.max_element());
    // The tenth percentile: a narrowing sets the spacing, a closed tip's last voxels do not.
    let small = radii[radii.len() / 10];
    let bent = samples.iter().map(|x| x.curvature).fold(0.0, f64::max);
    let mut spacing = options.spacing * small;
    if bent > 0.0 {
        spacing = spacing.min(options.bend / bent);
    }
    // Where the lumen widens or narrows, knots close enough that the wall moves at most
    // `change` of the smoothing between them (blending sections further apart steps rather
    // than glides): the radius's slope, averaged over a window of the smallest radius
    // (the distance map's voxel steps average out).
    let window = ((small / voxel).round() as usize).max(2);
    let mean: Vec<f64> = (0..samples.len())
        .map(|i| {
            let (a, b) = (
                i.saturating_sub(window),
                (i + window).min(samples.len() - 1),
            );
            samples[a..=b].iter().map(|x| x.radius).sum::<f64>() / (b - a + 1) as f64
        })
        .collect();
    let ds = samples.get(1).map_or(length, |x| x.s) - samples[0].s;
    let slope = mean
        .windows(2)
        .map(|w| (w[1] - w[0]).abs() / ds)
        .fold(0.0, f64::max);
    if slope > 0.0 {
        spacing = spacing.min(options.change * options.section_smoothing * small / slope);
    }
    // Knots no closer than the image's coarsest voxel side: each contour carries the distance
    // map's own error, independent between knots a voxel apart, and sections fitted exactly
    // through contours closer than that fit the error. The PSP blend of their alternating
    // sizes then ribs the wall, with a curvature that grows as the inverse square of the
    // spacing.
    // The floor gives way to half the coarsest side where, at the floor, the wall would move
    // by more than the whole smoothing between knots (a lesion's flank steeper than the
    // smoothing over a voxel): sections that far apart step the flank by more than the map's
    // error. (Figures: docs/reconstruction.md, "Knot spacing".)
    let floor = if slope * coarsest > options.section_smoothing * small {
        0.5 * coarsest
    } else {
        coarsest
    };
    spacing.clamp(floor.min(length), length)
}

/// The sections' layout for knots `step` apart.
fn layout(options: &ModelOptions, step: f64) -> Layout {
    Layout {
        field: options.field,
        spacing: step,
        falloff: options.falloff,
        strict: false,
    }
}

/// Knots along `centerline` at most `spacing` apart, uniform, and the step between them. A
/// joined end has a knot on it; a free end's knot sits the cap's reach
/// ([`Layout::cap_reach`]) before where the lumen ends (D at the centreline's end further
/// on), so that the model's cap closes where the segmentation does rather than a cap's
/// length beyond or short of it.
fn knot_places(
    d: &DistanceAt<'_>,
    centerline: &Centerline,
    free_ends: [bool; 2],
    spacing: f64,
    kernel: &Kernel,
    options: &ModelOptions,
) -> (Vec<f64>, f64) {
    let length = centerline.length();
    let beyond = |s: f64| d(centerline.point(s)).unwrap_or(0.0).max(0.0);
    let (before, after) = (beyond(0.0), beyond(length));
    let reach_per_mm = layout(options, 1.0).cap_reach(kernel);
    let mut step = spacing;
    let mut span = (0.0, length);
    // The reach scales with the step and the step with the span: a few rounds settle both.
    for _ in 0..4 {
        let reach = reach_per_mm * step;
        span = (
            if free_ends[0] {
                (reach - before).clamp(0.0, 0.25 * length)
            } else {
                0.0
            },
            if free_ends[1] {
                (length + after - reach).clamp(0.75 * length, length)
            } else {
                length
            },
        );
        let knots = (((span.1 - span.0) / spacing).ceil() as usize).max(1);
        step = (span.1 - span.0) / knots as f64;
    }
    let knots = ((span.1 - span.0) / step).round().max(1.0) as usize;
    (
        (0..=knots).map(|i| span.0 + step * i as f64).collect(),
        step,
    )
}

/// A circle of radius `r`, counter-clockwise: the stand-in contour of a knot whose plane
/// holds no closed lumen curve.
fn circle(r: f64) -> Vec<glam::DVec2> {
    (0..64)
        .map(|k| {
            let a = TAU * k as f64 / 64.0;
            glam::DVec2::new(a.cos(), a.sin()) * r
        })
        .collect()
}

/// The start camera: a quarter of the way along the widest branch (by its largest radius),
/// looking along it.
fn camera(branches: &[Branch], reports: &[BranchReport]) -> Option<CameraStart> {
    let (widest, _) = reports
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.radius.1.total_cmp(&b.1.radius.1))?;
    let points: Vec<DVec3> = branches[widest]
        .centerline
        .iter()
        .map(|&p| DVec3::from(p))
        .collect();
    let line = Centerline::new(&points).ok()?;
    let s = 0.25 * line.length();
    let (p, t) = (line.point(s), line.tangent(s));
    Some(CameraStart {
        position: p.into(),
        look_at: (p + t * 10.0).into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Section;

    fn section(s: f64, polygon: Vec<[f64; 2]>) -> Section {
        Section {
            s,
            center: [0.0, 0.0, s],
            tangent: [0.0, 0.0, 1.0],
            normal: [1.0, 0.0, 0.0],
            polygon,
            smoothing: 0.3,
            extent: (-0.5, 0.5),
            falloff: 0.5,
        }
    }

    #[test]
    fn a_section_its_reader_refuses_is_left_out_and_named() {
        let square = vec![[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
        let bowtie = vec![[-1.0, -1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, 1.0]];
        let mut scene = Scene {
            format: 1,
            name: "tube".into(),
            field: Field {
                smoothness: 2,
                level: 0.45,
                blend: 0.2,
            },
            branches: vec![Branch {
                name: "tube".into(),
                parent: None,
                centerline: vec![[0.0, 0.0, 0.0], [0.0, 0.0, 2.0]],
                sections: vec![
                    section(0.0, square.clone()),
                    section(1.0, bowtie),
                    section(2.0, square),
                ],
            }],
            camera: None,
            notes: None,
        };
        let left_out = leave_out_invalid_sections(&mut scene).unwrap();
        assert_eq!(left_out.len(), 1);
        assert_eq!((left_out[0].branch, left_out[0].s), (0, 1.0));
        assert!(left_out[0].why.contains("not simple"), "{}", left_out[0]);
        assert_eq!(scene.branches[0].sections.len(), 2);
        assert!(crate::scene::parse_scene(&crate::scene::write_scene(&scene), "t").is_ok());

        // A branch's only section is not left out: that is an error, not a smaller scene.
        scene.branches[0].sections.truncate(1);
        scene.branches[0].sections[0].polygon.swap(1, 2);
        assert!(matches!(
            leave_out_invalid_sections(&mut scene),
            Err(ModelError::Invalid(_))
        ));
    }
}

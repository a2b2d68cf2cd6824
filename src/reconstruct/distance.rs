//! The signed Euclidean distance of a segmentation, mm: [`signed_distance`] gives every voxel
//! of a mask, a label map or a level set its distance to the lumen's boundary, positive inside
//! and negative outside, on the segmentation's own grid. The probing sphere of the skeleton
//! ([`super::probe`]; Hull, "Accurate geometry reconstruction of vascular structures using
//! implicit splines", section 4.3.1) reads its local radius from this function.
//!
//! # The boundary
//!
//! Voxel centres are first classified, inside or outside ([`inside`]). Every grid edge that
//! joins an inside centre to an outside one (6-neighbours) carries one point of the boundary,
//! the edge's *crossing*:
//!
//! - mask and label map: the edge's midpoint, so that a flat boundary between two layers of
//!   voxels lies halfway between their centres;
//! - level set (a fractional segmentation as the level set of its value less 0.5): the zero
//!   of the linear interpolation of its two values, t = φa / (φa − φb) from a, which is
//!   where φh, the trilinear interpolation of the level set, vanishes on that edge. Only the
//!   level set's sign, its values at the ends of crossing edges and, for the closest points
//!   below, its values within 2 voxels of them are read, so values far from zero (vmtk
//!   clamps its level set to ±3.52) never enter a distance.
//!
//! Let C be the set of crossings and d_C(v) = min over c in C of |v − c|, the exact Euclidean
//! distance with the grid's spacing h = (hx, hy, hz). The direction matrix is a rotation and
//! changes no distance, so distances are computed in the grid's frame.
//!
//! # The value and its error
//!
//! Mask and label map: |s(v)| = d_C(v), exactly (to rounding) the distance to the midpoints.
//! - A flat boundary normal to axis a is exact: the m-th layer from it (m = 0, 1, ...) is at
//!   (m + ½) ha.
//! - Each crossing is the centre of a face of F, the surface of the union of the inside
//!   voxels' boxes, so dist(v, F) ≤ |s(v)| ≤ dist(v, F) + w, w half the largest face
//!   diagonal, ½ max over a of √(Σ over b ≠ a of hb²).
//! - Where the mask samples a surface S (a voxel is inside when its centre is), S crosses each
//!   crossing edge within ha / 2 of its midpoint, so |s(v)| ≥ dist(v, S) − max(h) / 2. A mask
//!   cannot tell where S lies between two centres, so errors up to ha / 2 are its own.
//!
//! Level set: the boundary S is that of the inside of φh, and C lies on it. Every point of S
//! lies in a grid cell that holds a crossing (a trilinear function takes its extremes at its
//! cell's corners), so dist(v, S) ≥ d_C − g, g = |h| the cell's diagonal. From v's nearest
//! crossing, a few Newton steps along S seek v's closest point on it: each moves in the
//! tangent plane by the tangential part of v − c, scaled by 1 / (1 + κν) (κ the curvature of
//! S along the previous step, ν v's height over the plane), and projects back onto S along
//! the interpolated central-difference gradient. |s(v)| is the least of d_C and the
//! distances to the points of S they visit. Hence always
//! dist(v, S) ≤ |s(v)| ≤ d_C ≤ dist(v, S) + g (to 1e-5 mm). Within those bounds:
//! - a planar level set is exact (up to the rounding of f32 values) wherever v's closest
//!   point is in the hull of the voxel centres, the region the search keeps to;
//! - on a ball given as its signed distance the error is nearly all S's own departure from
//!   the sphere (trilinear interpolation shrinks a sphere by about Σ ha² / 8R);
//! - the search is local: where the level set bends at the voxel scale, S may have points
//!   nearer to v than those reached from v's nearest crossing, which a search from the
//!   nearest crossings of all 27 voxels around v finds.
//!
//! (Figures, masks' and level sets': docs/reconstruction.md, "The signed distance's error".)
//!
//! Signs: inside voxels are ≥ 0 (a mask's at least min(h) / 2), outside voxels ≤ 0.
//!
//! Non-finite values: a NaN is outside in every segmentation (no comparison holds for it), ±∞
//! on the side its sign puts it. Where that would place the boundary the volume is refused,
//! the offending voxels counted and the first named: a level set's NaN or ±∞ at a crossing's
//! end or next to one (the values the crossings and their gradients read), a mask's or label
//! map's NaN next to an inside voxel. Elsewhere they decide nothing and are left.
//!
//! # Algorithm
//!
//! Felzenszwalb & Huttenlocher, "Distance transforms of sampled functions" (Theory of
//! Computing 8, 2012): the squared distance is separable, so it is computed one axis at a
//! time, along each line the lower envelope of the parabolas (x − q)² h² + f(q). For the
//! crossings on the edges of axis a: first the exact 1-D distance along each line of a to the
//! crossings on it, then the lower envelope along the two other axes; the answer is the least
//! over the three edge axes. Each envelope carries its parabolas' crossings along (the feature
//! transform). Every pass is O(n) per line, its lines run in parallel (rayon); the work
//! holds about 36 bytes per voxel (40 for a level set). A level set's search then costs
//! about ten trilinear samples per voxel.

use glam::{DMat3, DVec3};
use rayon::prelude::*;

use crate::volume::Volume;

/// Which voxels of a volume are in the lumen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Segmentation {
    /// A binary mask: inside where the value is above 0.5.
    Mask,
    /// A label map: inside where the value equals the label.
    Label(i64),
    /// A level set: inside where the value is below 0 (`inside_negative`, vmtk's convention)
    /// or above 0.
    LevelSet { inside_negative: bool },
    /// A fractional segmentation: each voxel the fraction of it inside the lumen, 0 to 1
    /// (3D Slicer's fractional labelmap scaled to 1; the phantoms' images), perhaps
    /// blurred and noised: the level set `value - 0.5`, positive inside.
    Fraction,
}

impl std::fmt::Display for Segmentation {
    /// How the notes and messages name it: `a binary mask`, `label 3`, `a level set, negative
    /// inside`, `lumen fractions`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Segmentation::Mask => write!(f, "a binary mask"),
            Segmentation::Label(label) => write!(f, "label {label}"),
            Segmentation::LevelSet { inside_negative } => write!(
                f,
                "a level set, {} inside",
                if *inside_negative {
                    "negative"
                } else {
                    "positive"
                }
            ),
            Segmentation::Fraction => write!(f, "lumen fractions"),
        }
    }
}

impl Segmentation {
    /// Whether a voxel of value `value` is inside.
    fn contains(self, value: f32) -> bool {
        match self {
            Segmentation::Mask => value > 0.5,
            Segmentation::Label(label) => f64::from(value) == label as f64,
            Segmentation::LevelSet {
                inside_negative: true,
            } => value < 0.0,
            Segmentation::LevelSet {
                inside_negative: false,
            } => value > 0.0,
            Segmentation::Fraction => value > 0.5,
        }
    }

    /// What no voxel has when none is inside.
    fn absent(self) -> String {
        match self {
            Segmentation::Mask => "no value above 0.5".into(),
            Segmentation::Label(label) => format!("label {label} not present"),
            Segmentation::LevelSet {
                inside_negative: true,
            } => "no value below 0".into(),
            Segmentation::LevelSet {
                inside_negative: false,
            } => "no value above 0".into(),
            Segmentation::Fraction => "no fraction above 0.5".into(),
        }
    }

    /// What every voxel has when all are inside.
    fn everywhere(self) -> String {
        match self {
            Segmentation::Mask => "every value is above 0.5".into(),
            Segmentation::Label(label) => format!("every voxel is label {label}"),
            Segmentation::LevelSet {
                inside_negative: true,
            } => "every value is below 0".into(),
            Segmentation::LevelSet {
                inside_negative: false,
            } => "every value is above 0".into(),
            Segmentation::Fraction => "every fraction is above 0.5".into(),
        }
    }

    /// The value a level set's boundary is at (`Fraction`'s 0.5), `None` for a mask or a
    /// label map, whose boundary lies midway between voxel centres.
    fn zero(self) -> Option<f64> {
        match self {
            Segmentation::Mask | Segmentation::Label(_) => None,
            Segmentation::LevelSet { .. } => Some(0.0),
            Segmentation::Fraction => Some(0.5),
        }
    }
}

/// Why a signed distance could not be computed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DistanceError {
    #[error("the volume is empty: dims {0:?}")]
    Empty([usize; 3]),
    #[error("the volume's dims {dims:?} do not match its {values} values")]
    Shape { dims: [usize; 3], values: usize },
    #[error("the spacing {0:?} is not finite and positive")]
    Spacing([f64; 3]),
    #[error("the direction matrix is not orthonormal: |DᵀD − I| = {0:.3e}")]
    Direction(f64),
    #[error(
        "the segmentation has no voxel inside: {}; values range from {min} to {max}.{hint}",
        .segmentation.absent()
    )]
    NoneInside {
        segmentation: Segmentation,
        min: f32,
        max: f32,
        hint: String,
    },
    #[error(
        "the segmentation has every voxel inside ({}), so no boundary; values range from {min} \
         to {max}.{hint}",
        .segmentation.everywhere()
    )]
    AllInside {
        segmentation: Segmentation,
        min: f32,
        max: f32,
        hint: String,
    },
    #[error(
        "read as {segmentation}, {percent:.1}% of the grid is inside, more than a vessel fills \
         its image ({}%); values range from {min} to {max}.{hint}",
        MOST_INSIDE * 100.0
    )]
    MostlyInside {
        segmentation: Segmentation,
        percent: f64,
        min: f32,
        max: f32,
        hint: String,
    },
    /// A volume read as a binary mask that holds several labels, which would be merged.
    #[error(
        "the volume holds {count} labels: {labels}; say which is the lumen with --label N, or \
         unite several with --label N,M"
    )]
    SeveralLabels { count: usize, labels: String },
    /// Level set values the boundary reads (at a crossing's ends and their 6-neighbours)
    /// that are NaN or infinite: `count` of them, the first in memory order at `voxel`
    /// (i, j, k), of `value`; `total` non-finite voxels in the whole volume.
    #[error(
        "the level set is not finite at {count} voxel{} next to its boundary, the first at voxel \
         {voxel:?} ({value}), where its values place the boundary ({total} non-finite voxel{} \
         in all)",
        plural(*.count),
        plural(*.total)
    )]
    NonFinite {
        voxel: [usize; 3],
        value: f32,
        count: usize,
        total: usize,
    },
    /// NaN voxels of a mask or label map next to an inside voxel, where they would decide
    /// where the boundary is: `count` of them, the first in memory order at `voxel` (i, j, k);
    /// `total` NaN voxels in the whole volume.
    #[error(
        "{count} NaN voxel{} next to the lumen, the first at voxel {voxel:?}: a NaN is neither \
         inside nor outside ({total} NaN voxel{} in all)",
        plural(*.count),
        plural(*.total)
    )]
    NanVoxels {
        voxel: [usize; 3],
        count: usize,
        total: usize,
    },
    #[error("the boundary crosses {0} grid edges, more than 2^32 − 1")]
    TooManyCrossings(usize),
    /// A fractional segmentation whose values are not fractions: the median of its values
    /// above 0.5, and the largest.
    #[error(
        "a fractional segmentation's values run from 0 to 1, and inside the lumen they are \
         about 1; here the values above 0.5 have a median of {median} (the largest is \
         {max}): scale them to 1, or read the volume as a label map (--label) or a level \
         set (--inside)"
    )]
    NotFractions { median: f32, max: f32 },
}

/// The largest median a fractional segmentation's values above 0.5 may have: the lumen's
/// own voxels are 1 (noise moves a median little), a labelmap of 0 to 255 or -108 to 108,
/// or an intensity image, is far above.
const MOST_INSIDE_MEDIAN: f32 = 1.5;

/// Refuses a fractional segmentation whose values inside the lumen (above 0.5) have a
/// median above [`MOST_INSIDE_MEDIAN`]: read as fractions, their boundary would be anywhere
/// and the edge fit ([`super::partial_volume`]) would fit nonsense.
fn check_fractions(volume: &Volume) -> Result<(), DistanceError> {
    let mut inside: Vec<f32> = volume
        .data
        .par_iter()
        .copied()
        .filter(|&v| v > 0.5 && v.is_finite())
        .collect();
    if inside.is_empty() {
        return Ok(());
    }
    let middle = inside.len() / 2;
    let (_, &mut median, _) = inside.select_nth_unstable_by(middle, f32::total_cmp);
    if median > MOST_INSIDE_MEDIAN {
        let max = inside.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        return Err(DistanceError::NotFractions { median, max });
    }
    Ok(())
}

/// "s" unless `n` is 1.
fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// Largest entry of |DᵀD − I| accepted as orthonormal (direction cosines in files are often
/// written to 6 digits).
const ORTHONORMAL_TOLERANCE: f64 = 1e-4;

/// Newton steps of a level set's closest point along its boundary, and of each projection
/// onto the boundary; a projection has arrived when its step is below `ON_SURFACE` mm, and
/// the closest point when its step along the boundary is below `CLOSE_ENOUGH` mm (which
/// changes the distance by about its square over twice the distance).
const CLOSEST_STEPS: usize = 4;
const PROJECTION_STEPS: usize = 8;
const ON_SURFACE: f64 = 1e-5;
const CLOSE_ENOUGH: f64 = 1e-3;

/// No crossing (a squared distance that is still infinite).
const NONE: u32 = u32::MAX;

/// Whether each voxel of `volume` is inside `segmentation`, index like `volume.data`.
pub fn inside(volume: &Volume, segmentation: &Segmentation) -> Vec<bool> {
    volume
        .data
        .par_iter()
        .map(|&value| segmentation.contains(value))
        .collect()
}

/// The most of a grid a lumen may fill: a vessel tree fills a few percent of its image, a
/// cropped vessel or aneurysm up to about half. More means the segmentation is read the wrong
/// way round (a level set without `--inside`, a mask of the background).
pub const MOST_INSIDE: f64 = 0.75;

/// Refuses a segmentation of `volume` that a vessel's could not be: a binary mask that holds
/// several labels (which it would merge), or one whose inside voxels (by [`inside`]) are none,
/// all, or more than [`MOST_INSIDE`] of the grid, saying what the values look like and which
/// reading of them fits. `reconstruct` and `validate` check their
/// inputs by it; the signed distance itself needs only a boundary.
pub fn plausible(volume: &Volume, segmentation: &Segmentation) -> Result<(), DistanceError> {
    if *segmentation == Segmentation::Mask
        && let Some(counts) = crate::volume::labels::label_counts(volume)
        && counts.len() > 1
    {
        return Err(DistanceError::SeveralLabels {
            count: counts.len(),
            labels: crate::volume::labels::describe(&counts),
        });
    }
    refuse(
        volume,
        segmentation,
        &inside(volume, segmentation),
        MOST_INSIDE,
    )
}

/// Refuses a segmentation whose `inside` voxels are none or all: it has no boundary.
fn has_boundary(
    volume: &Volume,
    segmentation: &Segmentation,
    inside: &[bool],
) -> Result<(), DistanceError> {
    refuse(volume, segmentation, inside, 1.0)
}

/// Refuses none inside, all inside, and more than `most` of the grid inside, with [`hint`].
fn refuse(
    volume: &Volume,
    segmentation: &Segmentation,
    inside: &[bool],
    most: f64,
) -> Result<(), DistanceError> {
    let count = inside.par_iter().filter(|&&i| i).count();
    let share = count as f64 / inside.len().max(1) as f64;
    if count > 0 && count < inside.len() && share <= most {
        return Ok(());
    }
    let (min, max) = volume.finite_range();
    let segmentation = *segmentation;
    let hint = hint(volume, segmentation, min, max);
    Err(if count == 0 {
        DistanceError::NoneInside {
            segmentation,
            min,
            max,
            hint,
        }
    } else if count == inside.len() {
        DistanceError::AllInside {
            segmentation,
            min,
            max,
            hint,
        }
    } else {
        DistanceError::MostlyInside {
            segmentation,
            percent: 100.0 * share,
            min,
            max,
            hint,
        }
    })
}

/// What `volume`'s values look like, and how to read them, for a message where
/// `segmentation` found none, all or most of the grid inside: empty, or a sentence that
/// starts with a space.
fn hint(volume: &Volume, segmentation: Segmentation, min: f32, max: f32) -> String {
    let whole = volume
        .data
        .iter()
        .filter(|v| v.is_finite())
        .all(|v| v.fract() == 0.0);
    let both_signs = min < 0.0 && max > 0.0;
    let mask = matches!(segmentation, Segmentation::Mask | Segmentation::Fraction);
    match segmentation {
        _ if min > max => " No value is finite.".into(),
        Segmentation::Label(_) => String::new(),
        Segmentation::LevelSet {
            inside_negative: true,
        } if both_signs => {
            " If the lumen is where the values are positive, give --inside positive.".into()
        }
        Segmentation::LevelSet { .. } if both_signs => {
            " If the lumen is where the values are negative (vmtk's and ITK's level sets), give \
             --inside negative."
                .into()
        }
        _ if both_signs && !whole => " The values have both signs, as a level set's or a signed \
             distance's: give --inside negative (vmtk, ITK) or --inside positive."
            .into(),
        _ if mask && whole && max > 1.0 && max <= 65535.0 && min >= 0.0 => format!(
            " The values are whole numbers from {min} to {max}, as a label map's: give \
             --label N for the lumen's label (or --fraction for a fractional labelmap scaled to 1)."
        ),
        _ if mask && max - min > 100.0 => " The values span a wide range, as an intensity image's \
             (CT in HU, MR): this needs a segmentation, not the scan."
            .into(),
        _ => String::new(),
    }
}

/// The signed distance, mm, from each voxel centre of `volume` to the boundary of
/// `segmentation`: positive inside, negative outside, on the same grid (dims, spacing, origin,
/// direction). The boundary and the error bounds are the module's.
pub fn signed_distance(
    volume: &Volume,
    segmentation: &Segmentation,
) -> Result<Volume, DistanceError> {
    let values = signed_distance_f64(volume, segmentation)?;
    Ok(Volume {
        dims: volume.dims,
        spacing: volume.spacing,
        origin: volume.origin,
        direction: volume.direction,
        data: values.into_iter().map(|d| d as f32).collect(),
    })
}

/// [`signed_distance`]'s values in f64, index like `volume.data`.
pub fn signed_distance_f64(
    volume: &Volume,
    segmentation: &Segmentation,
) -> Result<Vec<f64>, DistanceError> {
    check_grid(volume)?;
    if *segmentation == Segmentation::Fraction {
        check_fractions(volume)?;
    }
    let dims = volume.dims;
    let h = volume.spacing.to_array();
    let inside = inside(volume, segmentation);
    has_boundary(volume, segmentation, &inside)?;
    let level_set = segmentation.zero().is_some();
    let grid = Grid {
        dims,
        h,
        values: &volume.data,
        zero: segmentation.zero().unwrap_or(0.0),
        inside: &inside,
    };
    grid.check_finite(level_set)?;
    let crossings = grid.crossings(level_set)?;
    if crossings.all.len() >= NONE as usize {
        return Err(DistanceError::TooManyCrossings(crossings.all.len()));
    }
    let nearest = grid.nearest_crossings(&crossings);
    let surface = level_set.then(|| Surface::new(&grid, &nearest.d2));
    Ok((0..inside.len())
        .into_par_iter()
        .map(|o| {
            // Every voxel has a nearest crossing: there is one, and the passes reach all lines.
            let d_c = nearest.d2[o].sqrt();
            let magnitude = match &surface {
                Some(surface) => {
                    let c = crossings.all[nearest.crossing[o] as usize].at(h);
                    let v = grid.position(grid.index(o));
                    surface.closest(v, c, d_c)
                }
                None => d_c,
            };
            if inside[o] { magnitude } else { -magnitude }
        })
        .collect())
}

/// Refuses a volume whose grid is empty, does not match its data, or has a bad spacing or
/// direction.
fn check_grid(volume: &Volume) -> Result<(), DistanceError> {
    let dims = volume.dims;
    let voxels = dims.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
    if voxels == Some(0) && volume.data.is_empty() {
        return Err(DistanceError::Empty(dims));
    }
    if voxels != Some(volume.data.len()) {
        return Err(DistanceError::Shape {
            dims,
            values: volume.data.len(),
        });
    }
    let h = volume.spacing.to_array();
    if !h.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(DistanceError::Spacing(h));
    }
    let d = volume.direction;
    // A NaN entry counts as infinitely far from orthonormal.
    let deviation = (d.transpose() * d - DMat3::IDENTITY)
        .to_cols_array()
        .iter()
        .map(|e| if e.is_nan() { f64::INFINITY } else { e.abs() })
        .fold(0.0, f64::max);
    if deviation > ORTHONORMAL_TOLERANCE {
        return Err(DistanceError::Direction(deviation));
    }
    Ok(())
}

/// Where the boundary crosses the grid edge from voxel `from` to its neighbour along `axis`:
/// `t` of the way.
#[derive(Clone, Copy, Debug)]
struct Crossing {
    from: [usize; 3],
    axis: usize,
    t: f64,
}

impl Crossing {
    /// The crossing's position in the grid's frame, mm (index times spacing).
    fn at(&self, h: [f64; 3]) -> DVec3 {
        let mut p = self.from.map(|i| i as f64);
        p[self.axis] += self.t;
        DVec3::from(p) * DVec3::from(h)
    }
}

/// All crossings, grouped by edge axis and by line: those on line `l` of axis `a` are
/// `all[starts[a][l]..starts[a][l + 1]]`, in order along it. Lines of axis a are numbered as
/// in the layout where a is fastest (see [`strides`]).
struct Crossings {
    all: Vec<Crossing>,
    starts: [Vec<usize>; 3],
}

/// Squared distances (mm²) and the crossing each is measured to, in the layout where axis
/// `fast` is fastest.
struct Field {
    d2: Vec<f64>,
    crossing: Vec<u32>,
    fast: usize,
}

/// The two axes other than `axis`, in order.
fn others(axis: usize) -> [usize; 2] {
    match axis {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    }
}

/// Memory steps along i, j, k of the layout where axis `fast` is fastest, then the other two
/// in order; `fast` = 0 is the volume's own layout.
fn strides(dims: [usize; 3], fast: usize) -> [usize; 3] {
    let [p, q] = others(fast);
    let mut s = [0; 3];
    s[fast] = 1;
    s[p] = dims[fast];
    s[q] = dims[fast] * dims[p];
    s
}

/// A checked volume's geometry and classification.
struct Grid<'a> {
    dims: [usize; 3],
    h: [f64; 3],
    values: &'a [f32],
    /// The level set's boundary value, subtracted from every value read as a level set.
    zero: f64,
    inside: &'a [bool],
}

impl Grid<'_> {
    /// The index (i, j, k) of memory offset `o`.
    fn index(&self, o: usize) -> [usize; 3] {
        let [nx, ny, _] = self.dims;
        [o % nx, (o / nx) % ny, o / (nx * ny)]
    }

    fn offset(&self, [i, j, k]: [usize; 3]) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    /// The level set at `index`, less its boundary value; an error where it is not finite
    /// (which [`Grid::check_finite`] has already refused wherever the boundary reads it).
    fn finite(&self, index: [usize; 3]) -> Result<f64, DistanceError> {
        let value = self.values[self.offset(index)];
        if value.is_finite() {
            Ok(f64::from(value) - self.zero)
        } else {
            Err(DistanceError::NonFinite {
                voxel: index,
                value,
                count: 1,
                total: 1,
            })
        }
    }

    /// The 6-neighbours of voxel `index` in the grid.
    fn neighbours(&self, index: [usize; 3]) -> impl Iterator<Item = [usize; 3]> {
        (0..3).flat_map(move |axis| {
            let down = index[axis].checked_sub(1);
            let up = Some(index[axis] + 1).filter(|&x| x < self.dims[axis]);
            [down, up].into_iter().flatten().map(move |x| {
                let mut n = index;
                n[axis] = x;
                n
            })
        })
    }

    /// Whether voxel `index` is an end of a crossing: a 6-neighbour is on the other side.
    fn on_boundary(&self, index: [usize; 3]) -> bool {
        let inside = self.inside[self.offset(index)];
        self.neighbours(index)
            .any(|n| self.inside[self.offset(n)] != inside)
    }

    /// Refuses the non-finite values that would place the boundary. A level set's values are
    /// read at the crossings' ends and their 6-neighbours (the crossings and the gradients
    /// there): none of those may be NaN or infinite. A mask or label map reads only which side
    /// each voxel is on, and a NaN is on neither: none may be next to an inside voxel (±∞
    /// compare as any value does). Elsewhere a NaN (outside, as it is in every segmentation)
    /// or an infinity decides nothing and is left; NaN padding beyond a scan's field of view
    /// is common. The error counts the offending voxels and names the first in memory order.
    fn check_finite(&self, level_set: bool) -> Result<(), DistanceError> {
        let bad: Vec<usize> = self
            .values
            .par_iter()
            .enumerate()
            .filter(|&(_, v)| {
                if level_set {
                    !v.is_finite()
                } else {
                    v.is_nan()
                }
            })
            .map(|(o, _)| o)
            .collect();
        let decides = |&o: &usize| {
            let index = self.index(o);
            if level_set {
                self.on_boundary(index) || self.neighbours(index).any(|n| self.on_boundary(n))
            } else {
                self.neighbours(index).any(|n| self.inside[self.offset(n)])
            }
        };
        let deciding: Vec<usize> = bad.par_iter().copied().filter(decides).collect();
        let Some(&first) = deciding.first() else {
            return Ok(());
        };
        let voxel = self.index(first);
        Err(if level_set {
            DistanceError::NonFinite {
                voxel,
                value: self.values[first],
                count: deciding.len(),
                total: bad.len(),
            }
        } else {
            DistanceError::NanVoxels {
                voxel,
                count: deciding.len(),
                total: bad.len(),
            }
        })
    }

    /// Every edge between an inside and an outside voxel, with its crossing: the midpoint,
    /// or for a level set the zero of the linear interpolation.
    fn crossings(&self, level_set: bool) -> Result<Crossings, DistanceError> {
        let mut all = Vec::new();
        let mut starts: [Vec<usize>; 3] = Default::default();
        for (axis, starts) in starts.iter_mut().enumerate() {
            let [p, q] = others(axis);
            let lines: Vec<Vec<Crossing>> = (0..self.dims[p] * self.dims[q])
                .into_par_iter()
                .map(|line| {
                    let mut index = [0; 3];
                    index[p] = line % self.dims[p];
                    index[q] = line / self.dims[p];
                    let mut found = Vec::new();
                    for x in 1..self.dims[axis] {
                        let mut from = index;
                        from[axis] = x - 1;
                        index[axis] = x;
                        if self.inside[self.offset(from)] == self.inside[self.offset(index)] {
                            continue;
                        }
                        let t = if level_set {
                            let (a, b) = (self.finite(from)?, self.finite(index)?);
                            a / (a - b)
                        } else {
                            0.5
                        };
                        found.push(Crossing { from, axis, t });
                    }
                    Ok(found)
                })
                .collect::<Result<_, _>>()?;
            starts.reserve(lines.len() + 1);
            for line in lines {
                starts.push(all.len());
                all.extend(line);
            }
            starts.push(all.len());
        }
        Ok(Crossings { all, starts })
    }

    /// The level set at voxel `index` and its gradient by central differences (one-sided at
    /// the grid's faces, zero along an axis of one voxel).
    fn derivatives(&self, index: [usize; 3]) -> Result<Derivatives, DistanceError> {
        let mut gradient = DVec3::ZERO;
        for axis in 0..3 {
            let n = self.dims[axis];
            if n < 2 {
                continue;
            }
            let (mut lo, mut hi) = (index, index);
            lo[axis] = index[axis].saturating_sub(1);
            hi[axis] = (index[axis] + 1).min(n - 1);
            gradient[axis] = (self.finite(hi)? - self.finite(lo)?)
                / ((hi[axis] - lo[axis]) as f64 * self.h[axis]);
        }
        Ok(Derivatives {
            value: self.finite(index)?,
            gradient,
        })
    }

    /// The position of voxel `index` in the grid's frame, mm (index times spacing).
    fn position(&self, index: [usize; 3]) -> DVec3 {
        DVec3::from(index.map(|i| i as f64)) * DVec3::from(self.h)
    }

    /// Each voxel's squared distance to its nearest crossing and that crossing, in the
    /// volume's layout.
    fn nearest_crossings(&self, crossings: &Crossings) -> Field {
        let n: usize = self.dims.iter().product();
        let mut best = Field {
            d2: vec![f64::INFINITY; n],
            crossing: vec![NONE; n],
            fast: 0,
        };
        for axis in 0..3 {
            let [p, q] = others(axis);
            let along = self.along_lines(crossings, axis);
            let field = self.envelope(self.envelope(along, p), q);
            self.merge(&mut best, &field);
        }
        best
    }

    /// The exact distance along each line of `axis` to the crossings on its edges.
    fn along_lines(&self, crossings: &Crossings, axis: usize) -> Field {
        let n = self.dims[axis];
        let total = self.values.len();
        let h = self.h[axis];
        let starts = &crossings.starts[axis];
        let mut d2 = vec![f64::INFINITY; total];
        let mut nearest = vec![NONE; total];
        d2.par_chunks_mut(n)
            .zip(nearest.par_chunks_mut(n))
            .enumerate()
            .for_each(|(line, (d2, nearest))| {
                let first = starts[line];
                let on_line = &crossings.all[first..starts[line + 1]];
                let position = |c: &Crossing| (c.from[axis] as f64 + c.t) * h;
                let mut next = 0;
                for x in 0..n {
                    let px = x as f64 * h;
                    while next < on_line.len() && position(&on_line[next]) < px {
                        next += 1;
                    }
                    for k in [next.wrapping_sub(1), next] {
                        if let Some(c) = on_line.get(k) {
                            let dx = px - position(c);
                            if dx * dx < d2[x] {
                                d2[x] = dx * dx;
                                nearest[x] = (first + k) as u32;
                            }
                        }
                    }
                }
            });
        Field {
            d2,
            crossing: nearest,
            fast: axis,
        }
    }

    /// Felzenszwalb & Huttenlocher's pass along `axis`: each value becomes the least of
    /// f(q) + ((x − q) h)² over its line, with the crossing of the least.
    fn envelope(&self, src: Field, axis: usize) -> Field {
        let n = self.dims[axis];
        let [p, q] = others(axis);
        let s = strides(self.dims, src.fast);
        let h = self.h[axis];
        let total = src.d2.len();
        let mut d2 = vec![0.0; total];
        let mut nearest = vec![NONE; total];
        d2.par_chunks_mut(n)
            .zip(nearest.par_chunks_mut(n))
            .enumerate()
            .for_each_init(
                || Envelope::with_capacity(n),
                |envelope, (line, (d2, nearest))| {
                    let base = (line % self.dims[p]) * s[p] + (line / self.dims[p]) * s[q];
                    envelope.f.clear();
                    envelope.from.clear();
                    for x in 0..n {
                        envelope.f.push(src.d2[base + x * s[axis]]);
                        envelope.from.push(src.crossing[base + x * s[axis]]);
                    }
                    envelope.lower(h, d2, nearest);
                },
            );
        Field {
            d2,
            crossing: nearest,
            fast: axis,
        }
    }

    /// Keeps in `best` (the volume's layout) the nearer of its and `field`'s crossings.
    fn merge(&self, best: &mut Field, field: &Field) {
        let [nx, ny, _] = self.dims;
        let s = strides(self.dims, field.fast);
        best.d2
            .par_chunks_mut(nx)
            .zip(best.crossing.par_chunks_mut(nx))
            .enumerate()
            .for_each(|(row, (d2, nearest))| {
                let base = (row % ny) * s[1] + (row / ny) * s[2];
                for i in 0..nx {
                    let o = base + i * s[0];
                    if field.d2[o] < d2[i] {
                        d2[i] = field.d2[o];
                        nearest[i] = field.crossing[o];
                    }
                }
            });
    }
}

/// One line's samples and the lower envelope of their parabolas.
struct Envelope {
    /// f(q), squared distances, mm²; infinite where no crossing has reached yet.
    f: Vec<f64>,
    /// The crossing of each f(q).
    from: Vec<u32>,
    /// The envelope's parabolas, by their q.
    sites: Vec<usize>,
    /// Where each of `sites` starts to be the least, in index units.
    starts: Vec<f64>,
}

impl Envelope {
    fn with_capacity(n: usize) -> Self {
        Envelope {
            f: Vec::with_capacity(n),
            from: Vec::with_capacity(n),
            sites: Vec::with_capacity(n),
            starts: Vec::with_capacity(n),
        }
    }

    /// Writes min over q of f(q) + ((x − q) h)², and its crossing, for each x of the line.
    fn lower(&mut self, h: f64, d2: &mut [f64], nearest: &mut [u32]) {
        let (f, sites, starts) = (&self.f, &mut self.sites, &mut self.starts);
        sites.clear();
        starts.clear();
        let h2 = h * h;
        for q in (0..f.len()).filter(|&q| f[q].is_finite()) {
            let start = loop {
                let (Some(&r), Some(&z)) = (sites.last(), starts.last()) else {
                    break f64::NEG_INFINITY;
                };
                let (qf, rf) = (q as f64, r as f64);
                let s = ((f[q] / h2 + qf * qf) - (f[r] / h2 + rf * rf)) / (2.0 * (qf - rf));
                if s > z {
                    break s;
                }
                sites.pop();
                starts.pop();
            };
            sites.push(q);
            starts.push(start);
        }
        if sites.is_empty() {
            d2.fill(f64::INFINITY);
            nearest.fill(NONE);
            return;
        }
        let mut k = 0;
        for (x, (d2, nearest)) in d2.iter_mut().zip(nearest.iter_mut()).enumerate() {
            while k + 1 < sites.len() && starts[k + 1] <= x as f64 {
                k += 1;
            }
            let dx = (x as f64 - sites[k] as f64) * h;
            *d2 = dx * dx + f[sites[k]];
            *nearest = self.from[sites[k]];
        }
    }
}

/// A level set's value and gradient at a voxel.
#[derive(Clone, Copy, Debug)]
struct Derivatives {
    value: f64,
    gradient: DVec3,
}

/// A level set's boundary S, the zero set of φh, the trilinear interpolation of the level set
/// (its crossings are on it); ĝ, the trilinear interpolation of the voxels' central-difference
/// gradients, gives S its normal.
struct Surface<'a> {
    grid: &'a Grid<'a>,
    /// For each voxel, its derivatives' place in `derivatives`, or [`NONE`] for a voxel too
    /// far from the crossings to be a corner of a cell the search visits.
    at: Vec<u32>,
    derivatives: Vec<Derivatives>,
}

impl<'a> Surface<'a> {
    /// The derivatives of the voxels within 2 voxels (any direction) of a crossing's ends,
    /// chosen by their squared distance `d2` to the nearest crossing.
    fn new(grid: &'a Grid<'a>, d2: &[f64]) -> Self {
        let h = DVec3::from(grid.h);
        let reach = 2.0 * h.length() + h.max_element();
        let near: Vec<usize> = (0..d2.len())
            .into_par_iter()
            .filter(|&o| d2[o] <= reach * reach)
            .collect();
        let derivatives: Vec<Option<Derivatives>> = near
            .par_iter()
            .map(|&o| grid.derivatives(grid.index(o)).ok())
            .collect();
        let mut at = vec![NONE; d2.len()];
        let mut kept = Vec::with_capacity(near.len());
        for (&o, d) in near.iter().zip(derivatives) {
            if let Some(d) = d {
                at[o] = kept.len() as u32;
                kept.push(d);
            }
        }
        Surface {
            grid,
            at,
            derivatives: kept,
        }
    }

    /// φh and ĝ at `x` (grid frame, mm); `None` outside the hull of the voxel centres or in a
    /// cell with a corner far from the crossings or of a non-finite value.
    fn sample(&self, x: DVec3) -> Option<(f64, DVec3)> {
        let (dims, h) = (self.grid.dims, self.grid.h);
        let mut cell = [0; 3];
        let mut w = [0.0; 3];
        for axis in 0..3 {
            let q = x[axis] / h[axis];
            let last = (dims[axis] - 1) as f64;
            if !(-1e-9..=last + 1e-9).contains(&q) {
                return None;
            }
            // The cell's lower corner: at most the last but one voxel (q ≥ 0 up to rounding).
            cell[axis] = (q as usize).min(dims[axis].saturating_sub(2));
            w[axis] = (q - cell[axis] as f64).clamp(0.0, 1.0);
        }
        let (mut value, mut gradient) = (0.0, DVec3::ZERO);
        for corner in 0..8 {
            let mut index = cell;
            let mut weight = 1.0;
            for axis in 0..3 {
                let up = corner >> axis & 1 == 1;
                index[axis] = (cell[axis] + usize::from(up)).min(dims[axis] - 1);
                weight *= if up { w[axis] } else { 1.0 - w[axis] };
            }
            let d = self
                .derivatives
                .get(self.at[self.grid.offset(index)] as usize)?;
            value += weight * d.value;
            gradient += weight * d.gradient;
        }
        Some((value, gradient))
    }

    /// The point of S that Newton's steps along ĝ reach from `x`, with the unit ĝ there.
    fn project(&self, mut x: DVec3) -> Option<(DVec3, DVec3)> {
        for _ in 0..PROJECTION_STEPS {
            let (value, gradient) = self.sample(x)?;
            let step = gradient * (value / gradient.length_squared());
            if !step.is_finite() {
                return None;
            }
            x -= step;
            if step.length() <= ON_SURFACE {
                return Some((x, gradient.try_normalize()?));
            }
        }
        None
    }

    /// The distance from `v` to S, searched from the crossing `c` nearest to it, at
    /// `d_c`: the least of d_c and the |v − c_k| of Newton's steps along S towards v's
    /// closest point, c_0 the projection of c onto S. Each step moves along the tangent
    /// plane, scaled by 1 / (1 + κν), κ the curvature of S along the previous step and ν v's
    /// height over the plane, and projects back onto S; the search ends where a step leaves
    /// the cells near the crossings or the hull of the voxel centres. Every c_k is on S, so
    /// the result is never below the distance (to [`ON_SURFACE`]).
    fn closest(&self, v: DVec3, c: DVec3, d_c: f64) -> f64 {
        let Some((mut c, mut normal)) = self.project(c) else {
            return d_c;
        };
        let mut best = d_c.min(v.distance(c));
        let mut scale = 1.0;
        for _ in 0..CLOSEST_STEPS {
            let height = normal.dot(v - c);
            let step = (v - c - height * normal) * scale;
            if step.length() <= CLOSE_ENOUGH {
                break;
            }
            let Some((next, next_normal)) = self.project(c + step) else {
                break;
            };
            let moved = next - c;
            let curvature = (next_normal - normal).dot(moved) / moved.length_squared();
            (c, normal) = (next, next_normal);
            best = best.min(v.distance(c));
            scale = 1.0 / (1.0 + curvature * normal.dot(v - c)).max(0.1);
        }
        best
    }
}

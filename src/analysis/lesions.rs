//! Automatic lesion detection on an area curve, with no manual input.
//!
//! The project's algorithm, on the samples that are valid and not at a junction ("used"):
//!
//! 1. **Healthy trend.** A line d_trend(s) = a + b s is fitted to the circle-equivalent
//!    diameter by Siegel's repeated median (slope: median over i of the median over j of the
//!    pairwise slopes; intercept: median of d_i - b s_i). Its breakdown point is 50%, so
//!    lesions and aneurysms covering less than half the branch do not bias it. At most
//!    [`LesionConfig::max_fit_points`] evenly spaced samples enter the fit.
//! 2. **Candidates.** r(s) = d(s) / d_trend(s) - 1. A narrowing is a maximal run of
//!    consecutive used samples with r < -[`LesionConfig::deviation`], a dilation one with
//!    r > +deviation. Samples with |r| <= deviation are healthy. A narrowing that runs into
//!    the curve's first or last sample is the lumen closing at the branch's end (a free
//!    end's cap, or where the segmentation stops), not a stenosis: there is no lumen beyond
//!    it to narrow from. At a joined end the junction's samples are not used, so a narrowing
//!    just past a branch's origin (an ostial lesion) is still one.
//! 3. **Narrowing.** s_min is the sample of least area in the run, refined by the parabola
//!    through it and its two neighbours. The reference comes from the healthy lumen on both
//!    sides: the mean area of the healthy samples in a window of length
//!    max(window_diameters * d_trend, min_window) that ends at the nearest healthy sample
//!    proximal of the run's shoulders, and likewise distal. The shoulders are the contiguous
//!    used samples around s_min with d < extent_fraction * d_trend: they contain the run, and
//!    keeping the windows beyond them stops the lesion's own flanks (healthy by |r| <= 0.1
//!    but narrowed) from lowering the reference. A_ref at s_min interpolates linearly in s
//!    between the two windows' mean positions (one side alone where only one has healthy
//!    samples; the trend's area where neither has). Area stenosis 1 - A_min / A_ref,
//!    diameter stenosis 1 - d_min / d_ref with d_ref = 2 sqrt(A_ref / pi)
//!    (field-math.md section 8). The extent is the contiguous run of used samples around s_min
//!    with d < extent_fraction * d_ref. It is reported as [`LesionKind::Stenosis`] when the
//!    area stenosis is at least [`LesionConfig::min_area_stenosis`].
//! 4. **Dilation.** Likewise with the largest area; the extent is where
//!    d > (2 - extent_fraction) d_ref. It is [`LesionKind::Aneurysm`] when d_max >=
//!    aneurysm_ratio * d_ref (the clinical 1.5), else [`LesionKind::Dilation`]; never a
//!    stenosis. The healthy lumen beside an aneurysm is on the trend, so it is not a narrowing.

use serde::{Deserialize, Serialize};

use super::area::{AreaCurve, AreaSample};

/// Parameters of [`find_lesions`]; [`Default`] gives the project's values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LesionConfig {
    /// |r| beyond which a sample deviates from the trend: 0.1.
    pub deviation: f64,
    /// Least area stenosis reported: 0.2.
    pub min_area_stenosis: f64,
    /// d_max / d_ref from which a dilation is an aneurysm: 1.5.
    pub aneurysm_ratio: f64,
    /// Reference windows are max(window_diameters * d_trend, min_window) long: 2.
    pub window_diameters: f64,
    /// mm: 5.
    pub min_window: f64,
    /// A narrowing extends where d < extent_fraction * d_ref: 0.95.
    pub extent_fraction: f64,
    /// Most samples in the trend fit: 400.
    pub max_fit_points: usize,
}

impl Default for LesionConfig {
    fn default() -> LesionConfig {
        LesionConfig {
            deviation: 0.1,
            min_area_stenosis: 0.2,
            aneurysm_ratio: 1.5,
            window_diameters: 2.0,
            min_window: 5.0,
            extent_fraction: 0.95,
            max_fit_points: 400,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LesionKind {
    Stenosis,
    Dilation,
    Aneurysm,
}

/// One lesion on a branch. Lengths in mm, areas in mm^2.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lesion {
    pub kind: LesionKind,
    /// Position of the extreme area.
    pub s: f64,
    /// First and last s of the extent.
    pub start: f64,
    pub end: f64,
    /// The extreme area: least for a stenosis, largest for a dilation or aneurysm.
    pub area: f64,
    pub area_ref: f64,
    /// 1 - area / area_ref (negative for dilations).
    pub area_stenosis: f64,
    /// 1 - d / d_ref (negative for dilations).
    pub diameter_stenosis: f64,
    /// d / d_ref - 1 (negative for stenoses).
    pub dilation: f64,
}

/// The healthy diameter trend d_trend(s) = intercept + slope s, mm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trend {
    pub intercept: f64,
    pub slope: f64,
}

impl Trend {
    pub fn diameter(&self, s: f64) -> f64 {
        self.intercept + self.slope * s
    }
}

/// Whether a sample enters the analysis: valid, not at a junction, finite.
fn used(sample: &AreaSample) -> bool {
    sample.valid && !sample.junction && sample.s.is_finite() && sample.ce_diameter.is_finite()
}

/// The repeated-median line through the used samples of `curve` (step 1 of the module
/// documentation); `None` with fewer than two used samples at distinct s.
pub fn healthy_trend(curve: &AreaCurve, config: &LesionConfig) -> Option<Trend> {
    let points: Vec<(f64, f64)> = curve
        .samples
        .iter()
        .filter(|p| used(p))
        .map(|p| (p.s, p.ce_diameter))
        .collect();
    let limit = config.max_fit_points.max(2);
    let points: Vec<(f64, f64)> = if points.len() > limit {
        (0..limit)
            .map(|k| points[k * (points.len() - 1) / (limit - 1)])
            .collect()
    } else {
        points
    };
    let slopes: Vec<f64> = points
        .iter()
        .filter_map(|&(si, di)| {
            let pair: Vec<f64> = points
                .iter()
                .filter(|&&(sj, _)| sj != si)
                .map(|&(sj, dj)| (dj - di) / (sj - si))
                .collect();
            median(pair)
        })
        .collect();
    let slope = median(slopes)?;
    let intercept = median(points.iter().map(|&(s, d)| d - slope * s).collect())?;
    Some(Trend { intercept, slope })
}

/// The median of the finite `values`; `None` where there is none.
pub fn median(mut values: Vec<f64>) -> Option<f64> {
    values.retain(|v| v.is_finite());
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    Some(0.5 * (values[(n - 1) / 2] + values[n / 2]))
}

/// Deviation class of a sample from the trend.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Class {
    Unused,
    Narrow,
    Healthy,
    Wide,
}

/// The lesions of `curve` by the algorithm of the module documentation, in increasing s.
/// Empty where no trend can be fitted.
pub fn find_lesions(curve: &AreaCurve, config: &LesionConfig) -> Vec<Lesion> {
    let Some(trend) = healthy_trend(curve, config) else {
        return Vec::new();
    };
    let samples = &curve.samples;
    let classes: Vec<Class> = samples
        .iter()
        .map(|p| {
            let expected = trend.diameter(p.s);
            if !used(p) || expected.is_nan() || expected <= 0.0 {
                return Class::Unused;
            }
            let r = p.ce_diameter / expected - 1.0;
            if r < -config.deviation {
                Class::Narrow
            } else if r > config.deviation {
                Class::Wide
            } else {
                Class::Healthy
            }
        })
        .collect();
    let analysis = Analysis {
        samples,
        classes: &classes,
        trend,
        config,
    };
    let mut lesions = Vec::new();
    let mut i = 0;
    while i < samples.len() {
        let class = classes[i];
        let end = i + classes[i..].iter().take_while(|&&c| c == class).count();
        let closing = i == 0 || end == samples.len();
        let lesion = match class {
            Class::Narrow if closing => None,
            Class::Narrow => analysis
                .lesion(i..end, false)
                .filter(|l| l.area_stenosis >= config.min_area_stenosis),
            Class::Wide => analysis.lesion(i..end, true),
            Class::Unused | Class::Healthy => None,
        };
        lesions.extend(lesion);
        i = end;
    }
    lesions
}

struct Analysis<'a> {
    samples: &'a [AreaSample],
    classes: &'a [Class],
    trend: Trend,
    config: &'a LesionConfig,
}

impl Analysis<'_> {
    /// The lesion of the candidate run `run` (a narrowing, or a dilation when `wide`).
    fn lesion(&self, run: std::ops::Range<usize>, wide: bool) -> Option<Lesion> {
        let samples = &self.samples[run.clone()];
        let pick = |a: &&AreaSample, b: &&AreaSample| a.area.total_cmp(&b.area);
        let extreme = if wide {
            samples.iter().max_by(pick)
        } else {
            samples.iter().min_by(pick)
        }?;
        let k = run.start + samples.iter().position(|p| std::ptr::eq(p, extreme))?;
        let (s, area) = self.refine(k, wide);
        let outside = |p: &AreaSample, d: f64| {
            let f = self.config.extent_fraction;
            used(p)
                && if wide {
                    p.ce_diameter > (2.0 - f) * d
                } else {
                    p.ce_diameter < f * d
                }
        };
        let shoulders = self.span(k, |p| outside(p, self.trend.diameter(p.s)));
        let area_ref = self.reference_area(shoulders.0..shoulders.1 + 1, s)?;
        if area_ref.is_nan() || area_ref <= 0.0 {
            return None;
        }
        let d_ref = circle_diameter(area_ref);
        let (first, last) = self.span(k, |p| outside(p, d_ref));
        let (start, end) = (self.samples[first].s, self.samples[last].s);
        let ratio = area / area_ref;
        let kind = if !wide {
            LesionKind::Stenosis
        } else if ratio.sqrt() >= self.config.aneurysm_ratio {
            LesionKind::Aneurysm
        } else {
            LesionKind::Dilation
        };
        Some(Lesion {
            kind,
            s,
            start,
            end,
            area,
            area_ref,
            area_stenosis: 1.0 - ratio,
            diameter_stenosis: 1.0 - ratio.sqrt(),
            dilation: ratio.sqrt() - 1.0,
        })
    }

    /// (s, A) of the extreme at sample `k`, refined by the parabola through its neighbours
    /// when they are valid and the parabola opens the right way.
    fn refine(&self, k: usize, wide: bool) -> (f64, f64) {
        let at = |i: usize| &self.samples[i];
        let fallback = (at(k).s, at(k).area);
        if k == 0 || k + 1 >= self.samples.len() || !used(at(k - 1)) || !used(at(k + 1)) {
            return fallback;
        }
        let (s0, s1, s2) = (at(k - 1).s, at(k).s, at(k + 1).s);
        let (a0, a1, a2) = (at(k - 1).area, at(k).area, at(k + 1).area);
        let d1 = (a1 - a0) / (s1 - s0);
        let d2 = (a2 - a1) / (s2 - s1);
        let c = (d2 - d1) / (s2 - s0);
        let opens_right = if wide { c < 0.0 } else { c > 0.0 };
        if !(opens_right && c.is_finite() && d1.is_finite()) {
            return fallback;
        }
        let s = (0.5 * (s0 + s1) - d1 / (2.0 * c)).clamp(s0, s2);
        (s, a0 + d1 * (s - s0) + c * (s - s0) * (s - s1))
    }

    /// A_ref at `s` from the healthy windows beside the samples `lesion` (step 3 of the
    /// module documentation).
    fn reference_area(&self, lesion: std::ops::Range<usize>, s: f64) -> Option<f64> {
        let expected = self.trend.diameter(s);
        let window = (self.config.window_diameters * expected).max(self.config.min_window);
        let healthy = |i: &usize| self.classes[*i] == Class::Healthy;
        let proximal = (0..lesion.start).rev().find(healthy).map(|last| {
            let from = self.samples[last].s - window;
            self.window_mean((0..=last).rev().filter(healthy), |x| x >= from)
        });
        let distal = (lesion.end..self.samples.len()).find(healthy).map(|first| {
            let to = self.samples[first].s + window;
            self.window_mean((first..self.samples.len()).filter(healthy), |x| x <= to)
        });
        match (proximal, distal) {
            (Some((sp, ap)), Some((sd, ad))) if sd > sp => {
                let w = ((s - sp) / (sd - sp)).clamp(0.0, 1.0);
                Some(ap + w * (ad - ap))
            }
            (Some((_, a)), _) | (None, Some((_, a))) => Some(a),
            (None, None) => Some(0.25 * std::f64::consts::PI * expected * expected),
        }
    }

    /// (mean s, mean area) of the samples `ids` (walking away from a run) while `within(s)`.
    fn window_mean(
        &self,
        ids: impl Iterator<Item = usize>,
        within: impl Fn(f64) -> bool,
    ) -> (f64, f64) {
        let (mut n, mut sum_s, mut sum_a) = (0.0, 0.0, 0.0);
        for p in ids.map(|i| &self.samples[i]).take_while(|p| within(p.s)) {
            n += 1.0;
            sum_s += p.s;
            sum_a += p.area;
        }
        (sum_s / n, sum_a / n)
    }

    /// First and last index of the contiguous samples around `k` that are `inside` (`k`
    /// itself where it is not).
    fn span(&self, k: usize, inside: impl Fn(&AreaSample) -> bool) -> (usize, usize) {
        let first = (0..=k)
            .rev()
            .take_while(|&i| inside(&self.samples[i]))
            .last()
            .unwrap_or(k);
        let last = (k..self.samples.len())
            .take_while(|&i| inside(&self.samples[i]))
            .last()
            .unwrap_or(k);
        (first, last)
    }
}

/// 2 sqrt(A / pi).
fn circle_diameter(area: f64) -> f64 {
    2.0 * (area / std::f64::consts::PI).sqrt()
}

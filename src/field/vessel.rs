//! F, the field of a whole scene: branch fields (field-math.md section 5) united by the
//! smooth maximum (section 6), with its gradient, Lipschitz bounds (section 7) and the
//! support boxes that let an evaluation visit only the sections that matter.

use std::ops::Range;

use glam::{DVec2, DVec3};

use super::section::polygon_sum;
use super::work::{EvalWork, Tally};
use super::{
    Aabb, Kernel, Placement, SectionIndex, psp_weight, psp_weight_grad, psp_weight_lipschitz,
    section_field_lipschitz, smooth_max, smooth_max_grad,
};
use crate::scene::Scene;

/// The scene's parameters cannot make a field.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FieldError {
    #[error("smoothness {0} is outside 1..=4")]
    Smoothness(u32),
}

/// One section, placed and ready to evaluate.
#[derive(Clone, Debug)]
pub struct PlacedSection {
    /// Index of the branch, in file order.
    pub branch: usize,
    pub placement: Placement,
    /// This section's polygon in [`VesselField::vertices`].
    pub vertices: Range<usize>,
    /// delta_i.
    pub smoothing: f64,
    /// (a_i, b_i).
    pub extent: (f64, f64),
    /// delta_t,i.
    pub falloff: f64,
    /// The support box in local (u, v, t): outside it the section's term is exactly 0.
    pub local_min: DVec3,
    pub local_max: DVec3,
    /// The support box in world coordinates.
    pub world_box: Aabb,
    /// Bound on |grad (W_i S_i)|: |grad W_i| + |grad S_i| (field-math.md section 7).
    pub lipschitz: f64,
}

impl PlacedSection {
    /// Whether `local` (u, v, t) lies in the closed support box.
    #[inline]
    pub fn supports(&self, local: DVec3) -> bool {
        local.cmpge(self.local_min).all() && local.cmple(self.local_max).all()
    }
}

/// The SIS field F of one scene, float64: the reference every faster path is tested against.
#[derive(Clone, Debug)]
pub struct VesselField {
    kernel: Kernel,
    level: f64,
    blend: f64,
    sections: Vec<PlacedSection>,
    vertices: Vec<DVec2>,
    /// Section ids of each branch, contiguous, in file order.
    branches: Vec<Range<usize>>,
    index: SectionIndex,
}

/// Guard added to every world support box so that rounding in the world -> local map can
/// never put a point the local box test accepts outside the world box.
const BOX_GUARD: f64 = 1e-9;

impl VesselField {
    /// Places every section of `scene`. The scene should have passed the checks of
    /// [`crate::scene::parse_scene`]; this only refuses what would make no field at all.
    pub fn new(scene: &Scene) -> Result<VesselField, FieldError> {
        let m = scene.field.smoothness;
        let kernel = Kernel::new(m).ok_or(FieldError::Smoothness(m))?;
        let mut sections = Vec::new();
        let mut vertices = Vec::new();
        let mut branches = Vec::new();
        for (b, branch) in scene.branches.iter().enumerate() {
            let first = sections.len();
            for s in &branch.sections {
                let start = vertices.len();
                vertices.extend(s.polygon.iter().map(|&v| DVec2::from(v)));
                let poly = &vertices[start..];
                let (pmin, pmax) = poly.iter().fold(
                    (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
                    |(lo, hi), &v| (lo.min(v), hi.max(v)),
                );
                let placement = Placement::new(s.center.into(), s.tangent.into(), s.normal.into());
                let d = s.smoothing;
                let local_min = DVec3::new(pmin.x - d, pmin.y - d, s.extent.0 - s.falloff);
                let local_max = DVec3::new(pmax.x + d, pmax.y + d, s.extent.1 + s.falloff);
                let world_box = placement.world_box(local_min, local_max);
                let guard =
                    BOX_GUARD * (1.0 + world_box.max.abs().max(world_box.min.abs()).max_element());
                let lipschitz = psp_weight_lipschitz(&kernel, s.extent, s.falloff)
                    * DVec3::from(s.tangent).length()
                    + section_field_lipschitz(&kernel, d) * placement.plane_gain();
                sections.push(PlacedSection {
                    branch: b,
                    placement,
                    vertices: start..vertices.len(),
                    smoothing: d,
                    extent: s.extent,
                    falloff: s.falloff,
                    local_min,
                    local_max,
                    world_box: world_box.padded(guard),
                    lipschitz,
                });
            }
            branches.push(first..sections.len());
        }
        let boxes: Vec<Aabb> = sections.iter().map(|s| s.world_box).collect();
        let index = SectionIndex::build(&boxes);
        Ok(VesselField {
            kernel,
            level: scene.field.level,
            blend: scene.field.blend,
            sections,
            vertices,
            branches,
            index,
        })
    }

    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }

    /// h, the level: F = -h where no branch is active.
    pub fn level(&self) -> f64 {
        self.level
    }

    /// delta_b, the smooth-maximum range.
    pub fn blend(&self) -> f64 {
        self.blend
    }

    pub fn sections(&self) -> &[PlacedSection] {
        &self.sections
    }

    /// All polygon vertices; section i's are `vertices()[sections()[i].vertices]`.
    pub fn vertices(&self) -> &[DVec2] {
        &self.vertices
    }

    /// Section ids of each branch.
    pub fn branches(&self) -> &[Range<usize>] {
        &self.branches
    }

    pub fn index(&self) -> &SectionIndex {
        &self.index
    }

    /// The polygon of section `id`.
    pub fn polygon(&self, id: usize) -> &[DVec2] {
        &self.vertices[self.sections[id].vertices.clone()]
    }

    /// The world box of everything: outside it F = -h.
    pub fn bounds(&self) -> Aabb {
        self.sections
            .iter()
            .fold(Aabb::EMPTY, |b, s| b.union(&s.world_box))
    }

    /// F(p) (field-math.md section 6), visiting only the indexed candidates of p.
    #[inline]
    pub fn value(&self, p: DVec3) -> f64 {
        let ids = self.index.candidates(p).iter().map(|&i| i as usize);
        self.fold::<false>(ids, p, &mut ()).0
    }

    /// F(p) and grad F(p), exact up to rounding (every piece is differentiated
    /// analytically; see [`section_field_grad`](super::section_field_grad)). Where the set of
    /// active branches changes F may jump by up to A0 delta_b / 2, at values below -h + delta_b
    /// only; the gradient there is that of the side p is on.
    #[inline]
    pub fn value_grad(&self, p: DVec3) -> (f64, DVec3) {
        let ids = self.index.candidates(p).iter().map(|&i| i as usize);
        self.fold::<true>(ids, p, &mut ())
    }

    /// What [`VesselField::value`] at p does, counted by the same evaluation ([`Tally`]):
    /// for benchmarks (flops per evaluation) and for the per-pixel work of rendering.
    pub fn work(&self, p: DVec3) -> EvalWork {
        let mut work = EvalWork::default();
        let ids = self.index.candidates(p).iter().map(|&i| i as usize);
        self.fold::<false>(ids, p, &mut work);
        work
    }

    /// F(p) by testing every section's box: the definition, for checking the index.
    pub fn value_brute_force(&self, p: DVec3) -> f64 {
        self.fold::<false>(0..self.sections.len(), p, &mut ()).0
    }

    /// f_j(p), the field of branch `branch` alone (field-math.md section 5); -h where it is
    /// inactive or does not exist.
    pub fn branch_value(&self, branch: usize, p: DVec3) -> f64 {
        let ids = self.branches.get(branch).cloned().unwrap_or(0..0);
        self.branch_sum::<false>(ids, p)
            .map_or(-self.level, |(f, _)| f)
    }

    /// Whether branch `branch` is active at p: p lies in one of its sections' boxes.
    pub fn branch_active(&self, branch: usize, p: DVec3) -> bool {
        let ids = self.branches.get(branch).cloned().unwrap_or(0..0);
        self.sections[ids]
            .iter()
            .any(|s| s.supports(s.placement.local(p)))
    }

    /// f_j and its gradient over the sections `ids` of one branch; `None` when inactive.
    fn branch_sum<const GRAD: bool>(
        &self,
        ids: impl Iterator<Item = usize>,
        p: DVec3,
    ) -> Option<(f64, DVec3)> {
        let mut active = false;
        let mut sum = 0.0;
        let mut grad = DVec3::ZERO;
        for id in ids {
            let s = &self.sections[id];
            let local = s.placement.local(p);
            if !s.supports(local) {
                continue;
            }
            active = true;
            let (term, g) = self.section_term::<GRAD>(id, local, &mut ());
            sum += term;
            grad += g;
        }
        active.then_some((sum - self.level, grad))
    }

    /// W_i(t_i) S_i(u_i, v_i) and its world gradient, for a point inside the section's box.
    #[inline]
    fn section_term<const GRAD: bool>(
        &self,
        id: usize,
        local: DVec3,
        tally: &mut impl Tally,
    ) -> (f64, DVec3) {
        let s = &self.sections[id];
        let poly = &self.vertices[s.vertices.clone()];
        let uv = DVec2::new(local.x, local.y);
        if !GRAD {
            let w = psp_weight(&self.kernel, s.extent, s.falloff, local.z);
            if w == 0.0 {
                return (0.0, DVec3::ZERO);
            }
            return (
                w * polygon_sum::<false>(&self.kernel, poly, s.smoothing, uv, tally).0,
                DVec3::ZERO,
            );
        }
        let (w, dw) = psp_weight_grad(&self.kernel, s.extent, s.falloff, local.z);
        if w == 0.0 && dw == 0.0 {
            return (0.0, DVec3::ZERO);
        }
        let (sv, sg) = polygon_sum::<true>(&self.kernel, poly, s.smoothing, uv, tally);
        let pl = &s.placement;
        let grad = dw * sv * pl.tangent + w * (sg.x * pl.normal + sg.y * pl.binormal);
        (w * sv, grad)
    }

    /// The union over active branches, in file order, of the sections `ids` (ascending,
    /// so each branch's sections come together).
    /// `tally` counts what the evaluation does ([`Tally`]).
    fn fold<const GRAD: bool>(
        &self,
        ids: impl Iterator<Item = usize>,
        p: DVec3,
        tally: &mut impl Tally,
    ) -> (f64, DVec3) {
        let mut union: Option<(f64, DVec3)> = None;
        let mut unite = |f: f64, g: DVec3| {
            union = Some(match union {
                None => (f, g),
                Some((u, ug)) if GRAD => {
                    let (v, du, df) = smooth_max_grad(&self.kernel, self.blend, u, f);
                    (v, du * ug + df * g)
                }
                Some((u, _)) => (smooth_max(&self.kernel, self.blend, u, f), DVec3::ZERO),
            });
        };
        // The branch being summed: (branch, sum of terms, gradient), once active.
        let mut open: Option<(usize, f64, DVec3)> = None;
        for id in ids {
            tally.candidate();
            let s = &self.sections[id];
            let local = s.placement.local(p);
            if !s.supports(local) {
                continue;
            }
            tally.active_section();
            let (term, g) = self.section_term::<GRAD>(id, local, tally);
            match &mut open {
                Some((b, sum, grad)) if *b == s.branch => {
                    *sum += term;
                    *grad += g;
                }
                _ => {
                    tally.active_branch();
                    if let Some((_, sum, grad)) = open {
                        unite(sum - self.level, grad);
                    }
                    open = Some((s.branch, term, g));
                }
            }
        }
        if let Some((_, sum, grad)) = open {
            unite(sum - self.level, grad);
        }
        union.unwrap_or((-self.level, DVec3::ZERO))
    }

    /// L(region) of field-math.md section 7: the largest over branches of the summed bounds
    /// of that branch's sections whose boxes meet `region`. |F(p) - F(q)| <= L |p - q| for
    /// p, q in the region wherever the set of active branches is the same at p and q.
    pub fn lipschitz(&self, region: &Aabb) -> f64 {
        let mut per_branch = vec![0.0; self.branches.len()];
        for id in self.index.meeting(region) {
            let s = &self.sections[id as usize];
            if s.world_box.intersects(region) {
                per_branch[s.branch] += s.lipschitz;
            }
        }
        per_branch.into_iter().fold(0.0, f64::max)
    }
}

//! What an evaluation of F does, counted as it runs: the hardware-independent cost that
//! benchmarks report beside their timings. The evaluation itself takes a [`Tally`]; the
//! value path passes `()`, which counts nothing and compiles away, and
//! [`super::VesselField::work`] passes an [`EvalWork`], so the counts come from the very
//! loop whose cost they describe.

/// The events of one evaluation of F that its cost is made of.
pub trait Tally {
    /// The index offered a section (its box test ran).
    fn candidate(&mut self) {}
    /// A section's box holds the point: its weight W (and S where W is not 0) is evaluated.
    fn active_section(&mut self) {}
    /// The point is in a branch other than the previous section's: one more term of the
    /// smooth maximum.
    fn active_branch(&mut self) {}
    /// A section field S is evaluated over a polygon of `n` edges.
    fn edges(&mut self, _n: usize) {}
    /// An edge overlaps the kernel's window and is cut into pieces.
    fn edge_in_window(&mut self) {}
    /// A piece of an edge's integral: closed form (`quadrature` false) or Gauss-Legendre.
    fn piece(&mut self, _quadrature: bool) {}
}

/// Counts nothing: the value path.
impl Tally for () {}

/// The work of the section fields of one evaluation: how many edges, how many of them
/// overlap the kernel's window, and how many pieces were closed-form or quadrature.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SectionWork {
    pub edges: usize,
    pub edges_in_window: usize,
    pub closed_form_pieces: usize,
    pub quadrature_pieces: usize,
}

/// What one evaluation of F at a point does, counted (see [`super::VesselField::work`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EvalWork {
    /// Sections the index offered (their box test ran).
    pub candidates: usize,
    /// Sections whose box contains the point: their W and S were evaluated.
    pub active_sections: usize,
    pub active_branches: usize,
    /// The section fields' edge work, summed.
    pub section: SectionWork,
}

impl Tally for EvalWork {
    fn candidate(&mut self) {
        self.candidates += 1;
    }

    fn active_section(&mut self) {
        self.active_sections += 1;
    }

    fn active_branch(&mut self) {
        self.active_branches += 1;
    }

    fn edges(&mut self, n: usize) {
        self.section.edges += n;
    }

    fn edge_in_window(&mut self) {
        self.section.edges_in_window += 1;
    }

    fn piece(&mut self, quadrature: bool) {
        if quadrature {
            self.section.quadrature_pieces += 1;
        } else {
            self.section.closed_form_pieces += 1;
        }
    }
}

impl EvalWork {
    /// Floating-point operations of the value path (`VesselField::value`), counted by hand
    /// from the code for m = 2: 18 per candidate (world to local), 25 per active section
    /// (the weight, two H_m, and the product), 1 per edge (its window test), 19 more per
    /// edge in the kernel's window (two vertices to unit-width coordinates, slope, band cuts,
    /// the sum), 5 per piece (its midpoint test) plus 20 for a closed-form piece (two H_m) or
    /// 110 for a quadrature piece (5 nodes of K_m H_m), and 8 per smooth maximum.
    pub fn flops(&self) -> usize {
        let w = &self.section;
        18 * self.candidates
            + 25 * self.active_sections
            + w.edges
            + 19 * w.edges_in_window
            + 25 * w.closed_form_pieces
            + 115 * w.quadrature_pieces
            + 8 * self.active_branches.saturating_sub(1)
    }
}

//! The acceleration grid's classes are true: F > 0 everywhere in cells marked inside, F < 0
//! everywhere in cells marked outside, at random points of every such cell sampled.

use crate::common;

use angioscope::field::VesselField;
use angioscope::field::probes::Probe;
use angioscope::render::accel::{INSIDE, OUTSIDE, bake};
use glam::{DVec3, IVec3};

#[test]
fn cell_classes_are_true() {
    for name in ["tube", "stenosis", "crescent", "carotid", "tree"] {
        let field = VesselField::new(&common::scene(name)).unwrap();
        let grid = bake(&field);
        let (inside, outside, mixed) = grid.census();
        eprintln!(
            "{name}: {:.3} mm cells, {inside} inside, {outside} outside, {mixed} mixed",
            grid.cell
        );
        assert!(inside > 1000, "{name}: almost no cell is certified inside");
        let mut probe = Probe::new(7);
        let dims = grid.dims;
        let mut checked = 0;
        for (c, cell) in grid.cells.iter().enumerate() {
            let c = c as i32;
            // Every outside cell with a section nearby, and every inside cell, one in 7.
            if c % 7 != 0 || (cell.side == OUTSIDE && cell.lipschitz == 0.0) {
                continue;
            }
            let index = IVec3::new(c % dims.x, (c / dims.x) % dims.y, c / (dims.x * dims.y));
            let lo = grid.origin + index.as_dvec3() * grid.cell;
            for _ in 0..4 {
                let p = lo
                    + DVec3::new(probe.next_unit(), probe.next_unit(), probe.next_unit())
                        * grid.cell;
                let f = field.value(p);
                match cell.side {
                    INSIDE => assert!(f > 0.0, "{name}: F({p}) = {f} in an inside cell"),
                    OUTSIDE => assert!(f < 0.0, "{name}: F({p}) = {f} in an outside cell"),
                    _ => continue,
                }
                checked += 1;
            }
        }
        assert!(checked > 1000, "{name}: only {checked} points checked");
    }
}

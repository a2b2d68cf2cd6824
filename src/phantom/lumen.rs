//! Designed lumen cross-sections with exactly known areas: the ground truth of the phantoms.

use std::f64::consts::PI;

use glam::DVec2;

/// A lumen in a section plane, in the section's (u, v) mm (u along N, v along B).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lumen {
    /// A disc of `radius` centred at (`offset`, 0): `offset` != 0 is an eccentric lumen.
    Circle { radius: f64, offset: f64 },
    /// An ellipse with semi-axes `a` along u and `b` along v.
    Ellipse { a: f64, b: f64 },
    /// A crescent: the points within `half_width` of a circular arc of radius `bend` through
    /// the origin, centred at (0, -bend) and spanning `half_angle` to each side of +v. The
    /// origin lies mid-band, the inside of the arc is the concave side.
    Crescent {
        bend: f64,
        half_angle: f64,
        half_width: f64,
    },
}

impl Lumen {
    pub fn circle(radius: f64) -> Lumen {
        Lumen::Circle {
            radius,
            offset: 0.0,
        }
    }

    /// The exact area, mm^2. For the crescent, a Minkowski sum of an arc and a disc that
    /// does not overlap itself: 2 w L + pi w^2.
    pub fn area(&self) -> f64 {
        match *self {
            Lumen::Circle { radius, .. } => PI * radius * radius,
            Lumen::Ellipse { a, b } => PI * a * b,
            Lumen::Crescent {
                bend,
                half_angle,
                half_width,
            } => 2.0 * half_width * (2.0 * half_angle * bend) + PI * half_width * half_width,
        }
    }

    /// The smallest radius of curvature of the boundary, mm: what sets the section's
    /// smoothing and the knot spacing.
    pub fn feature(&self) -> f64 {
        match *self {
            Lumen::Circle { radius, .. } => radius,
            Lumen::Ellipse { a, b } => a.min(b).powi(2) / a.max(b),
            Lumen::Crescent { half_width, .. } => half_width,
        }
    }

    /// An upper bound on how far any boundary point moves from `self` to `other` (the same
    /// kind of lumen; infinite across kinds): what limits the knot spacing where a lumen
    /// changes along the skeleton.
    pub fn displacement(&self, other: &Lumen) -> f64 {
        match (*self, *other) {
            (
                Lumen::Circle { radius, offset },
                Lumen::Circle {
                    radius: r2,
                    offset: o2,
                },
            ) => (radius - r2).abs() + (offset - o2).abs(),
            (Lumen::Ellipse { a, b }, Lumen::Ellipse { a: a2, b: b2 }) => {
                (a - a2).abs().max((b - b2).abs())
            }
            (
                Lumen::Crescent {
                    bend,
                    half_angle,
                    half_width,
                },
                Lumen::Crescent {
                    bend: bend2,
                    half_angle: angle2,
                    half_width: width2,
                },
            ) => {
                2.0 * (bend - bend2).abs()
                    + (half_width - width2).abs()
                    + bend.max(bend2) * (half_angle - angle2).abs()
            }
            _ => f64::INFINITY,
        }
    }

    /// The boundary, counter-clockwise, as `n` or more points dense enough that its polygon
    /// differs from the curve by far less than the fit's tolerance.
    pub fn contour(&self, n: usize) -> Vec<DVec2> {
        let at = |a: f64| DVec2::new(a.cos(), a.sin());
        match *self {
            Lumen::Circle { radius, offset } => (0..n)
                .map(|i| DVec2::new(offset, 0.0) + radius * at(2.0 * PI * i as f64 / n as f64))
                .collect(),
            Lumen::Ellipse { a, b } => (0..n)
                .map(|i| {
                    let t = 2.0 * PI * i as f64 / n as f64;
                    DVec2::new(a * t.cos(), b * t.sin())
                })
                .collect(),
            Lumen::Crescent {
                bend,
                half_angle,
                half_width,
            } => {
                let centre = DVec2::new(0.0, -bend);
                // Angles measured from +u; the band spans pi/2 -+ half_angle.
                let (a0, a1) = (PI / 2.0 - half_angle, PI / 2.0 + half_angle);
                let quarter = n.div_ceil(4).max(8);
                let mut out = Vec::with_capacity(4 * quarter);
                let tip = |a: f64| centre + bend * at(a);
                for i in 0..quarter {
                    let a = a0 + (a1 - a0) * i as f64 / quarter as f64;
                    out.push(centre + (bend + half_width) * at(a));
                }
                for i in 0..quarter {
                    let a = a1 + PI * i as f64 / quarter as f64;
                    out.push(tip(a1) + half_width * at(a));
                }
                for i in 0..quarter {
                    let a = a1 - (a1 - a0) * i as f64 / quarter as f64;
                    out.push(centre + (bend - half_width) * at(a));
                }
                for i in 0..quarter {
                    let a = a0 + PI + PI * i as f64 / quarter as f64;
                    out.push(tip(a0) + half_width * at(a));
                }
                out
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    fn signed_area(p: &[DVec2]) -> f64 {
        (0..p.len())
            .map(|i| p[i].perp_dot(p[(i + 1) % p.len()]))
            .sum::<f64>()
            / 2.0
    }

    #[test]
    fn dense_contours_have_the_exact_area() {
        let lumens = [
            Lumen::circle(3.0),
            Lumen::Ellipse { a: 4.0, b: 2.0 },
            Lumen::Crescent {
                bend: 2.5,
                half_angle: 1.9,
                half_width: 1.0,
            },
        ];
        for lumen in lumens {
            let contour = lumen.contour(20_000);
            let a = signed_area(&contour);
            assert!(
                (a - lumen.area()).abs() < 1e-5 * lumen.area(),
                "{lumen:?}: {a}"
            );
        }
    }
}

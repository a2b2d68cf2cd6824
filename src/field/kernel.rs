//! The kernel K_m, the smooth unit step H_m and the smooth absolute value's A
//! (field-math.md sections 1 and 6), with the Gauss-Legendre rule that integrates
//! the section field's polynomial pieces exactly (section 3).

/// Smoothness m of the kernel, 1..=4 (field-math.md section 1).
pub const SMOOTHNESS_RANGE: std::ops::RangeInclusive<u32> = 1..=4;

/// Most Gauss-Legendre nodes any smoothness needs: 2m + 1 for m = 4.
const MAX_NODES: usize = 9;

/// K_m, H_m and A for one smoothness m, with their polynomial coefficients precomputed.
///
/// All functions take the unscaled argument u; the scaled forms of field-math.md are
/// K_delta(u) = `k(u / delta) / delta` and H_delta(u) = `h(u / delta)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Kernel {
    m: u32,
    /// c_m = (2m+1)! / (2^(2m+1) (m!)^2).
    c: f64,
    /// H_m(u) - 1/2 = sum_k h_coef[k] u^(2k+1) on |u| <= 1.
    h_coef: [f64; 5],
    /// A(w) - A0 = sum_k a_coef[k] w^(2k+2) on 0 <= w < 1.
    a_coef: [f64; 5],
    /// A(0) = A0.
    a0: f64,
    /// Gauss-Legendre nodes and weights on [-1, 1], 2m + 1 of them.
    nodes: [f64; MAX_NODES],
    weights: [f64; MAX_NODES],
}

impl Kernel {
    /// The kernel of smoothness `m`, or `None` outside 1..=4.
    pub fn new(m: u32) -> Option<Kernel> {
        if !SMOOTHNESS_RANGE.contains(&m) {
            return None;
        }
        let fact = |n: u32| (1..=n).map(f64::from).product::<f64>();
        let c = fact(2 * m + 1) / (2f64.powi(2 * m as i32 + 1) * fact(m) * fact(m));
        let mut h_coef = [0.0; 5];
        let mut a_coef = [0.0; 5];
        for k in 0..=m {
            let binom = fact(m) / (fact(k) * fact(m - k));
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            let odd = f64::from(2 * k + 1);
            h_coef[k as usize] = c * binom * sign / odd;
            // integral_0^w (2 H_m(s) - 1) ds, term by term.
            a_coef[k as usize] = 2.0 * c * binom * sign / (odd * (odd + 1.0));
        }
        let a0 = 1.0 - a_coef.iter().sum::<f64>();
        let (nodes, weights) = gauss_legendre(2 * m as usize + 1);
        Some(Kernel {
            m,
            c,
            h_coef,
            a_coef,
            a0,
            nodes,
            weights,
        })
    }

    /// The smoothness m.
    pub fn smoothness(&self) -> u32 {
        self.m
    }

    /// c_m, the kernel's peak value K_m(0).
    pub fn peak(&self) -> f64 {
        self.c
    }

    /// A0 = A(0) of the smooth absolute value (0.3125 for m = 2).
    pub fn smooth_abs_floor(&self) -> f64 {
        self.a0
    }

    /// The coefficients of H_m(u) - 1/2 = sum_k h_k u^(2k+1), k = 0..=m.
    pub fn smooth_step_coefficients(&self) -> &[f64] {
        &self.h_coef[..=self.m as usize]
    }

    /// The coefficients of A(w) - A0 = sum_k a_k w^(2k+2), k = 0..=m.
    pub fn smooth_abs_coefficients(&self) -> &[f64] {
        &self.a_coef[..=self.m as usize]
    }

    /// The 2m + 1 Gauss-Legendre nodes and weights on [-1, 1].
    pub fn gauss_rule(&self) -> (&[f64], &[f64]) {
        let n = 2 * self.m as usize + 1;
        (&self.nodes[..n], &self.weights[..n])
    }

    /// K_m(u) = c_m (1 - u^2)^m on |u| <= 1, else 0.
    #[inline]
    pub fn k(&self, u: f64) -> f64 {
        let q = 1.0 - u * u;
        if q <= 0.0 {
            0.0
        } else {
            self.c * q.powi(self.m as i32)
        }
    }

    /// K_m'(u) = -2 m c_m u (1 - u^2)^(m-1) on |u| <= 1, else 0.
    #[inline]
    pub fn dk(&self, u: f64) -> f64 {
        let q = 1.0 - u * u;
        if q <= 0.0 {
            0.0
        } else {
            -2.0 * f64::from(self.m) * self.c * u * q.powi(self.m as i32 - 1)
        }
    }

    /// H_m(u), the integral of K_m from -1 to u: 0 below -1, 1 above 1.
    #[inline]
    pub fn h(&self, u: f64) -> f64 {
        if u <= -1.0 {
            0.0
        } else if u >= 1.0 {
            1.0
        } else {
            0.5 + self.odd_poly(u)
        }
    }

    /// H_m(u) - 1/2 on |u| < 1 by Horner in u^2.
    #[inline]
    fn odd_poly(&self, u: f64) -> f64 {
        let u2 = u * u;
        let mut acc = 0.0;
        for k in (0..=self.m as usize).rev() {
            acc = acc * u2 + self.h_coef[k];
        }
        acc * u
    }

    /// A(w) of the smooth absolute value, w >= 0: A0 + integral_0^w (2 H_m - 1) below 1,
    /// w from 1 on (field-math.md section 6).
    #[inline]
    pub fn smooth_abs_unit(&self, w: f64) -> f64 {
        if w >= 1.0 {
            return w;
        }
        let w2 = w * w;
        let mut acc = 0.0;
        for k in (0..=self.m as usize).rev() {
            acc = acc * w2 + self.a_coef[k];
        }
        self.a0 + acc * w2
    }

    /// Integral of `f` over [lo, hi] by the 2m + 1 point Gauss-Legendre rule: exact for
    /// polynomials of degree <= 4m + 1, the degree of every section-field piece.
    #[inline]
    pub fn integrate(&self, lo: f64, hi: f64, mut f: impl FnMut(f64) -> f64) -> f64 {
        let half = 0.5 * (hi - lo);
        let mid = 0.5 * (hi + lo);
        let n = 2 * self.m as usize + 1;
        let mut sum = 0.0;
        for i in 0..n {
            sum += self.weights[i] * f(mid + half * self.nodes[i]);
        }
        sum * half
    }
}

/// Nodes and weights of the n-point Gauss-Legendre rule on [-1, 1], by Newton's method on
/// the Legendre polynomial P_n (converged to rounding; n <= 9 here).
fn gauss_legendre(n: usize) -> ([f64; MAX_NODES], [f64; MAX_NODES]) {
    let mut nodes = [0.0; MAX_NODES];
    let mut weights = [0.0; MAX_NODES];
    let nf = n as f64;
    for i in 0..n {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (p, d) = legendre(n, x);
            dp = d;
            let dx = p / d;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let (_, d) = legendre(n, x);
        if d != 0.0 {
            dp = d;
        }
        nodes[i] = x;
        weights[i] = 2.0 / ((1.0 - x * x) * dp * dp);
    }
    (nodes, weights)
}

/// P_n(x) and P_n'(x) by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, dp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants_match_sis_math() {
        let c = [0.75, 15.0 / 16.0, 35.0 / 32.0, 315.0 / 256.0];
        for m in 1..=4 {
            let k = Kernel::new(m).unwrap();
            assert!((k.peak() - c[m as usize - 1]).abs() < 1e-15);
            assert!((k.h(1.0 - 1e-15) - 1.0).abs() < 1e-12);
            assert!(k.h(-1.0 + 1e-15).abs() < 1e-12);
            assert!((k.smooth_abs_unit(1.0 - 1e-15) - 1.0).abs() < 1e-12);
        }
        assert!((Kernel::new(2).unwrap().smooth_abs_floor() - 0.3125).abs() < 1e-15);
        assert!(Kernel::new(0).is_none() && Kernel::new(5).is_none());
    }

    #[test]
    fn gauss_rule_is_exact_to_degree_4m_plus_1() {
        for m in 1..=4 {
            let k = Kernel::new(m).unwrap();
            let deg = 4 * m as i32 + 1;
            for d in 0..=deg {
                let exact = (2f64.powi(d + 1) - (-1f64).powi(d + 1)) / f64::from(d + 1);
                let got = k.integrate(-1.0, 2.0, |x| x.powi(d));
                assert!(
                    (got - exact).abs() < 1e-12 * exact.abs().max(1.0),
                    "m {m} deg {d}"
                );
            }
        }
    }
}

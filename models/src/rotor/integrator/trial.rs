//! What a trial step is made of: the right-hand side at a stage (with the stage's (sin, cos)
//! rotated from the step's start, [`Angle`]), stage combination, the error norm, and the result
//! with its dense output ([`Trial`], [`Dense`]).

use super::{Integrator, Plant, NY, Y};

/// Largest angle increment for which [`Angle::at`] rotates by the Taylor series instead of
/// calling `sin_cos`, rad: at 1/16 the series' truncation is below 1e-20; the larger increments
/// of long free-flight steps at speed take `sin_cos`.
const SERIES_RANGE: f64 = 0.0625;

/// Dense output of a trial step, for s in [0, 1] of the step.
#[derive(Clone, Copy)]
pub(super) enum Dense {
    /// DOPRI5's continuous extension of order 4 (the dopri5 code's rcont1..5).
    Dp([Y; 5]),
    /// Cubic Hermite on (y0, y1, h f0, h f1), for the Rosenbrock steps.
    Hermite([Y; 4]),
    /// DOP853's continuous extension of order 7: y0, then the dop853 code's rcont1..8.
    Dop853([Y; 8]),
}

impl Dense {
    #[inline]
    pub(super) fn eval(&self, s: f64, i: usize) -> f64 {
        match self {
            Dense::Dp(r) => dp_eval(r, s, i),
            Dense::Hermite([y0, y1, hf0, hf1]) => {
                let d = y1[i] - y0[i];
                y0[i] + s * d + s * (s - 1.0) * ((1.0 - 2.0 * s) * d + (s - 1.0) * hf0[i] + s * hf1[i])
            }
            Dense::Dop853(r) => {
                let (u, w) = (s, 1.0 - s);
                let inner = r[5][i] + w * (r[6][i] + u * r[7][i]);
                r[0][i] + u * (r[1][i] + w * (r[2][i] + u * (r[3][i] + w * (r[4][i] + u * inner))))
            }
        }
    }
}

/// DOPRI5's continuous extension `r` at fraction `s` of the step, component `i`.
#[inline]
pub(super) fn dp_eval(r: &[Y; 5], s: f64, i: usize) -> f64 {
    r[0][i] + s * (r[1][i] + (1.0 - s) * (r[2][i] + s * (r[3][i] + (1.0 - s) * r[4][i])))
}

/// A trial step from y0 over h, before the error test.
pub(super) struct Trial {
    pub(super) y1: Y,
    /// (sin, cos) of y1's angle, exact (`sin_cos`): the next step's [`Angle`].
    pub(super) sc1: (f64, f64),
    /// f(y1): the next step's f0 (DOPRI5 FSAL; RODAS5 evaluates it once the error test passes).
    pub(super) f1: Y,
    /// Error norm ([`Tol::norm`]): the step passes at <= 1.
    pub(super) err: f64,
    pub(super) dense: Dense,
}

/// The error norm's tolerances (see the module docs).
pub(super) struct Tol {
    pub(super) rtol: f64,
    pub(super) atol: [f64; NY],
}

impl Tol {
    #[inline]
    pub(super) fn norm(&self, y0: &Y, y1: &Y, e: &Y) -> f64 {
        let mut s = 0.0;
        for i in 0..NY {
            let sk = self.atol[i] + self.rtol * y0[i].abs().max(y1[i].abs());
            let r = e[i] / sk;
            s += r * r;
        }
        (s / NY as f64).sqrt()
    }
}

/// The angle at a step's start with its (sin, cos), computed once (`sin_cos`); a stage's
/// (sin, cos) is rotated from it by the stage's increment of theta (a few ulp from `sin_cos` of
/// the stage angle, without its cost: it was 45 % of a right-hand side).
#[derive(Clone, Copy)]
pub(super) struct Angle {
    pub(super) theta: f64,
    pub(super) s: f64,
    pub(super) c: f64,
}

impl Angle {
    #[inline]
    pub(super) fn new(theta: f64) -> Angle {
        let (s, c) = theta.sin_cos();
        Angle { theta, s, c }
    }

    /// (sin, cos) of `theta`: the rotation by d = theta - self.theta (exact in floating point for
    /// nearby angles) with the Taylor series of sin d and cos d - 1 for |d| <= 1/16 (truncation
    /// below 1e-20), else `sin_cos`.
    #[inline(always)]
    pub(super) fn at(&self, theta: f64) -> (f64, f64) {
        let d = theta - self.theta;
        if d.abs() <= SERIES_RANGE {
            const S3: f64 = 1.0 / 6.0;
            const S5: f64 = 1.0 / 20.0;
            const S7: f64 = 1.0 / 42.0;
            const S9: f64 = 1.0 / 72.0;
            const C4: f64 = 1.0 / 12.0;
            const C6: f64 = 1.0 / 30.0;
            const C8: f64 = 1.0 / 56.0;
            const C10: f64 = 1.0 / 90.0;
            let d2 = d * d;
            let sd = d - d * d2 * S3 * (1.0 - d2 * S5 * (1.0 - d2 * S7 * (1.0 - d2 * S9)));
            let cm1 = -0.5 * d2 * (1.0 - d2 * C4 * (1.0 - d2 * C6 * (1.0 - d2 * C8 * (1.0 - d2 * C10))));
            (self.s + (self.s * cm1 + self.c * sd), self.c + (self.c * cm1 - self.s * sd))
        } else {
            theta.sin_cos()
        }
    }
}

/// y + h sum a_j k_j: a stage argument or the solution of an explicit Runge-Kutta step.
#[inline(always)]
pub(super) fn comb(y: &Y, h: f64, terms: &[(f64, &Y)]) -> Y {
    let mut o = *y;
    for i in 0..NY {
        let mut s = 0.0;
        for (a, k) in terms {
            s += a * k[i];
        }
        o[i] += h * s;
    }
    o
}

impl Integrator {
    #[inline]
    pub(super) fn f(&mut self, plant: &Plant, y: &Y) -> Y {
        self.stats.rhs_evals += 1;
        let mut d = [0.0; NY];
        plant.rhs(y, &self.memory, &mut d);
        d
    }

    /// f at a stage: (sin, cos) of its angle rotated from the step's start `a0`.
    #[inline]
    pub(super) fn fs(&mut self, plant: &Plant, a0: &Angle, y: &Y) -> Y {
        self.stats.rhs_evals += 1;
        let (s, c) = a0.at(y[2]);
        let mut d = [0.0; NY];
        plant.rhs_sc(y, s, c, Some(&self.active), &self.memory, &mut d);
        d
    }

    /// f at a step's end, with the exact (sin, cos) of its angle for the next step.
    #[inline]
    pub(super) fn f_end(&mut self, plant: &Plant, y: &Y) -> (Y, (f64, f64)) {
        self.stats.rhs_evals += 1;
        let sc = y[2].sin_cos();
        let mut d = [0.0; NY];
        plant.rhs_sc(y, sc.0, sc.1, Some(&self.active), &self.memory, &mut d);
        (d, sc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rotated (sin, cos) of a stage agrees with `sin_cos` to a few ulp, on both sides of the
    /// series' range and at large angles.
    #[test]
    fn rotated_angle_matches_sin_cos() {
        for theta0 in [0.0, 0.3, -2.0, 1234.5678, 2.0e4] {
            let a = Angle::new(theta0);
            for d in [0.0, 1e-9, -3e-5, 0.01, -SERIES_RANGE, SERIES_RANGE, 0.07, -0.5] {
                let (s, c) = a.at(theta0 + d);
                let (se, ce) = (theta0 + d).sin_cos();
                assert!(
                    (s - se).abs() <= 4e-16 && (c - ce).abs() <= 4e-16,
                    "{theta0} + {d}: {s} {c} vs {se} {ce}"
                );
            }
        }
    }
}

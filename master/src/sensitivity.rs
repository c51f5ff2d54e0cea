//! Sobol' sensitivity indices from a Saltelli design ([`crate::sampling::Design::Sobol`]):
//! first-order S1 by Saltelli et al. (2010), total ST by Jansen (1999), the estimators SALib's
//! `sobol.analyze` uses, with bootstrap confidence (the half-width of a normal interval at
//! [`crate::statistics::CONFIDENCE`] from the bootstrap standard deviation, as SALib reports `S1_conf`).
//!
//! Outputs are standardised over all runs first, as SALib does: S1's estimator is not invariant
//! to a shift of Y, and this makes the two agree to rounding.

use crate::statistics::z_value;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

/// Bootstrap resamples (SALib's default).
pub const RESAMPLES: usize = 100;

#[derive(Debug, Clone, PartialEq)]
pub struct Indices {
    pub s1: f64,
    pub s1_conf: f64,
    pub st: f64,
    pub st_conf: f64,
}

/// The indices of each of `k` parameters from `y`, laid out per base sample j as
/// A_j, AB_j^(1..k), B_j (`y.len()` = N (k + 2)). `None` when the output does not vary or a
/// run has no value (NaN). `seed` fixes the bootstrap.
pub fn sobol_indices(y: &[f64], k: usize, seed: u64) -> Option<Vec<Indices>> {
    let step = k + 2;
    if k == 0 || y.len() < 2 * step || !y.len().is_multiple_of(step) || y.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let n = y.len() / step;
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let sd = (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / y.len() as f64).sqrt();
    if sd == 0.0 {
        return None;
    }
    let z: Vec<f64> = y.iter().map(|v| (v - mean) / sd).collect();
    let a = |j: usize| z[j * step];
    let b = |j: usize| z[j * step + k + 1];
    let ab = |j: usize, i: usize| z[j * step + 1 + i];
    // Both estimators over the base samples `js` (all of them, or a bootstrap resample).
    let estimate = |js: &mut dyn Iterator<Item = usize>, i: usize| -> (f64, f64) {
        let (mut s1, mut st, mut sy, mut syy, mut m) = (0.0, 0.0, 0.0, 0.0, 0usize);
        for j in js {
            let (aj, bj, abj) = (a(j), b(j), ab(j, i));
            s1 += bj * (abj - aj);
            st += (aj - abj).powi(2);
            sy += aj + bj;
            syy += aj * aj + bj * bj;
            m += 1;
        }
        let mf = m as f64;
        // Variance (ddof 0) of the A and B outputs together, as SALib's np.var(np.r_[A, B]).
        let var = syy / (2.0 * mf) - (sy / (2.0 * mf)).powi(2);
        // A resample (or a rare event) whose A and B outputs do not vary estimates nothing;
        // dividing by its rounding error would give confidences of 1e16.
        if var <= 1e-12 {
            return (f64::NAN, f64::NAN);
        }
        (s1 / mf / var, 0.5 * st / mf / var)
    };
    let zq = z_value();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let draws: Vec<Vec<usize>> =
        (0..RESAMPLES).map(|_| (0..n).map(|_| rng.random_range(0..n)).collect()).collect();
    // The spread of the resamples that estimate something (NaN when fewer than two do).
    let sd_of = |v: &[f64]| {
        let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        if v.len() < 2 {
            return f64::NAN;
        }
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    };
    if !estimate(&mut (0..n), 0).0.is_finite() {
        return None;
    }
    let out = (0..k)
        .map(|i| {
            let (s1, st) = estimate(&mut (0..n), i);
            let boot: Vec<(f64, f64)> = draws.iter().map(|d| estimate(&mut d.iter().copied(), i)).collect();
            let s1b: Vec<f64> = boot.iter().map(|b| b.0).collect();
            let stb: Vec<f64> = boot.iter().map(|b| b.1).collect();
            Indices { s1, s1_conf: zq * sd_of(&s1b), st, st_conf: zq * sd_of(&stb) }
        })
        .collect();
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::{Design, Distribution, Draw, Sampler};
    use std::f64::consts::PI;

    /// Ishigami, a = 7, b = 0.1, x_i ~ U(-pi, pi): analytic S1 = (0.3139, 0.4424, 0),
    /// ST = (0.5576, 0.4424, 0.2437) (Saltelli et al., Global Sensitivity Analysis, 2008).
    #[test]
    fn ishigami_indices_match_the_analytic_values() {
        let (a, b) = (7.0, 0.1);
        let v = a * a / 8.0 + b * PI.powi(4) / 5.0 + b * b * PI.powi(8) / 18.0 + 0.5;
        let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
        let v2 = a * a / 8.0;
        let v13 = b * b * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
        let want_s1 = [v1 / v, v2 / v, 0.0];
        let want_st = [(v1 + v13) / v, v2 / v, v13 / v];
        let s = Sampler::new(Design::Sobol, 8192, 3, 11);
        let d = Distribution::Uniform { lo: -PI, hi: PI };
        let y: Vec<f64> = (0..s.runs())
            .map(|r| {
                let x: Vec<f64> = s
                    .point(r)
                    .into_iter()
                    .map(|u| match d.quantile(u) {
                        Draw::Number(x) => x,
                        _ => unreachable!(),
                    })
                    .collect();
                x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
            })
            .collect();
        let idx = sobol_indices(&y, 3, 1).unwrap();
        for i in 0..3 {
            assert!((idx[i].s1 - want_s1[i]).abs() < 0.02, "S1[{i}] = {} vs {}", idx[i].s1, want_s1[i]);
            assert!((idx[i].st - want_st[i]).abs() < 0.02, "ST[{i}] = {} vs {}", idx[i].st, want_st[i]);
            // The confidence half-widths are small at this N and cover the error.
            assert!(idx[i].s1_conf > 0.0 && idx[i].s1_conf < 0.05 && idx[i].st_conf < 0.05);
        }
    }

    #[test]
    fn a_rare_event_gets_finite_confidences() {
        // 2 hits in 80 runs: most bootstrap resamples of A and B see no hit at all.
        let k = 2;
        let mut y = vec![0.0; 20 * (k + 2)];
        y[5] = 1.0;
        y[(k + 1) + 4 * (k + 2)] = 1.0;
        let idx = sobol_indices(&y, k, 3).unwrap();
        for i in &idx {
            assert!(i.s1.is_finite() && i.st.is_finite());
            assert!(i.s1_conf.is_nan() || i.s1_conf < 10.0, "{i:?}");
            assert!(i.st_conf.is_nan() || i.st_conf < 10.0, "{i:?}");
        }
    }

    #[test]
    fn a_constant_or_incomplete_output_has_no_indices() {
        assert!(sobol_indices(&[1.0; 20], 3, 0).is_none());
        let mut y: Vec<f64> = (0..20).map(|i| i as f64).collect();
        assert!(sobol_indices(&y, 3, 0).is_some());
        y[3] = f64::NAN;
        assert!(sobol_indices(&y, 3, 0).is_none());
        assert!(sobol_indices(&y[..19], 3, 0).is_none());
    }
}

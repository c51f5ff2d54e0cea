//! Intervals for the difference of a statistic between two independent ensembles, at the
//! confidence of every other interval ([`master::statistics::CONFIDENCE`]):
//! * two probabilities: Newcombe's hybrid score interval (his method 10, 1998), built from the
//!   Wilson interval of each side ([`master::statistics::event_stats`]), as statsmodels'
//!   `confint_proportions_2indep(..., method="newcomb")`;
//! * two means: Welch's interval (unequal variances, Welch-Satterthwaite degrees of freedom),
//!   as scipy's `ttest_ind(b, a, equal_var=False).confidence_interval()`.
//!
//! Both treat the two sides as independent. Grid points of one study share their random draws
//! (common random numbers), which correlates them positively: the intervals are then wider
//! than a paired analysis would give, never narrower.

use master::statistics::{event_stats, CONFIDENCE};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// A difference `b − a` with its interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Difference {
    pub(crate) value: f64,
    pub(crate) lo: f64,
    pub(crate) hi: f64,
}

/// A sample's size, mean and standard deviation (n − 1), as `statistics.csv` gives them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Moments {
    pub(crate) n: usize,
    pub(crate) mean: f64,
    pub(crate) std: f64,
}

/// `hits_b / n_b − hits_a / n_a` (each side as `(hits, n)`) with Newcombe's hybrid score
/// interval; `None` if a side has no runs.
pub(crate) fn of_proportions(a: (usize, usize), b: (usize, usize)) -> Option<Difference> {
    let (ea, eb) = (event_stats(a.0, a.1)?, event_stats(b.0, b.1)?);
    let value = eb.p - ea.p;
    // Each bound takes the near side of one Wilson interval and the far side of the other.
    let lo = value - (eb.p - eb.p_lo).hypot(ea.p_hi - ea.p);
    let hi = value + (eb.p_hi - eb.p).hypot(ea.p - ea.p_lo);
    Some(Difference { value, lo, hi })
}

/// `b.mean − a.mean` with Welch's interval; `None` if a side has fewer than 2 runs (no
/// spread to measure). Two sides without spread give the difference as exact.
pub(crate) fn of_means(a: Moments, b: Moments) -> Option<Difference> {
    if a.n < 2 || b.n < 2 || !a.std.is_finite() || !b.std.is_finite() {
        return None;
    }
    let value = b.mean - a.mean;
    let (va, vb) = (a.std * a.std / a.n as f64, b.std * b.std / b.n as f64);
    let se = (va + vb).sqrt();
    if se == 0.0 {
        return Some(Difference { value, lo: value, hi: value });
    }
    let df = (va + vb).powi(2) / (va * va / (a.n - 1) as f64 + vb * vb / (b.n - 1) as f64);
    let t = StudentsT::new(0.0, 1.0, df).ok()?.inverse_cdf(0.5 + CONFIDENCE / 2.0);
    Some(Difference { value, lo: value - t * se, hi: value + t * se })
}

#[cfg(test)]
mod tests {
    use super::{of_means, of_proportions, Moments};
    use master::statistics::value_stats;

    fn close(got: f64, want: f64) {
        assert!((got - want).abs() < 1e-9, "{got} against {want}");
    }

    /// Against statsmodels 0.14.6:
    /// `confint_proportions_2indep(k_b, n_b, k_a, n_a, method="newcomb", compare="diff")`,
    /// including a side at 0 and one at 1, where the Wald interval would collapse.
    #[test]
    fn newcombe_agrees_with_statsmodels() {
        let cases = [
            ((12, 50), (27, 60), 0.030650856992188336, 0.36830106809486707),
            ((0, 20), (5, 25), 0.004117448685351827, 0.3913095036954034),
            ((50, 50), (40, 50), -0.3303710593222542, -0.08705013819965718),
            ((3, 6), (3, 6), -0.44177725603643586, 0.44177725603643586),
        ];
        for (a, b, lo, hi) in cases {
            let d = of_proportions(a, b).unwrap();
            close(d.value, b.0 as f64 / b.1 as f64 - a.0 as f64 / a.1 as f64);
            close(d.lo, lo);
            close(d.hi, hi);
        }
        assert!(of_proportions((0, 0), (1, 2)).is_none());
    }

    fn moments(xs: &[f64]) -> Moments {
        let s = value_stats(xs).unwrap();
        Moments { n: s.n, mean: s.mean, std: s.std }
    }

    /// Against scipy 1.17.1: `ttest_ind(b, a, equal_var=False).confidence_interval(0.95)` on the
    /// same samples (their moments through master::statistics::value_stats, as statistics.csv).
    #[test]
    fn welch_agrees_with_scipy() {
        let a = moments(&[1.0, 2.5, 3.0, 4.5, 2.0, 3.5]);
        let b = moments(&[4.0, 5.5, 3.0, 6.5, 7.0, 5.0, 4.5, 6.0, 5.5]);
        let d = of_means(a, b).unwrap();
        close(d.lo, 1.0472400346905957);
        close(d.hi, 3.897204409753849);
        let a = moments(&[0.1, 0.2, 0.15, 0.12]);
        let b = moments(&[0.11, 0.3, 0.05, 0.2, 0.16]);
        let d = of_means(a, b).unwrap();
        close(d.lo, -0.0955150083989236);
        close(d.hi, 0.13851500839892353);
    }

    /// One run has no spread to measure; runs without spread differ exactly.
    #[test]
    fn welch_needs_two_runs_and_is_exact_without_spread() {
        let one = Moments { n: 1, mean: 1.0, std: f64::NAN };
        let flat = |mean| Moments { n: 5, mean, std: 0.0 };
        assert!(of_means(one, flat(1.0)).is_none());
        let d = of_means(flat(1.0), flat(3.0)).unwrap();
        assert_eq!((d.value, d.lo, d.hi), (2.0, 2.0, 2.0));
    }
}

//! Random designs for ensemble sweeps: distributions of one variable and the unit-hypercube
//! samplers (Monte Carlo, Latin hypercube, Saltelli's scheme on a Sobol' sequence) that feed them.
//!
//! Every value is a pure function of (seed, sample index, variable): the same case gets the same
//! numbers whatever `--jobs` or `--shard` is and on any machine. That is why the generators are
//! named exactly: ChaCha8 (rand's portable, seedable stream cipher RNG, one stream per sample)
//! and Burley's Owen-scrambled Sobol' sequence (`sobol_burley`, random access by index).
//! Distributions are applied by their quantile function to a unit sample u in (0, 1), so all
//! three designs share one transform (statrs provides the normal quantile).

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use statrs::distribution::{ContinuousCDF, Normal};

/// The largest base sample count of a Sobol' design: `sobol_burley` indexes points with 16 bits.
pub(crate) const SOBOL_MAX_SAMPLES: usize = 1 << 16;

/// The most random variables of a Sobol' design: A and B take 2 k of sobol_burley's dimensions.
pub(crate) const SOBOL_MAX_VARIABLES: usize = sobol_burley::NUM_DIMENSIONS as usize / 2;

/// The distribution of one swept variable (`[sweep.random]`).
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform on [lo, hi].
    Uniform {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// Optionally truncated to [min, max] (by the quantile of the truncated law, no rejection).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
        /// Lower truncation bound.
        min: Option<f64>,
        /// Upper truncation bound.
        max: Option<f64>,
    },
    /// exp(N(mu, sigma)).
    LogNormal {
        /// Mean of the logarithm.
        mu: f64,
        /// Standard deviation of the logarithm.
        sigma: f64,
    },
    /// One of the listed values, each with probability 1/len.
    Choice(Vec<toml::Value>),
    /// The variable's own value plus a uniform perturbation in [-s, s].
    Perturb {
        /// Half-width of the perturbation.
        s: f64,
    },
}

/// A value drawn from a [`Distribution`].
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Draw {
    Number(f64),
    /// A `choice`, as written in the study (integer, Boolean, string or float).
    Value(toml::Value),
    /// A `perturb`: the offset to add to the variable's base value.
    Offset(f64),
}

impl Distribution {
    /// Parses `{ uniform = [a, b] }`, `{ normal = [m, s], min = .., max = .. }`,
    /// `{ lognormal = [mu, sigma] }`, `{ choice = [..] }` or `{ perturb = s }`.
    pub(crate) fn from_toml(v: &toml::Value) -> std::result::Result<Distribution, String> {
        const FORMS: &str = "{ uniform = [a, b] }, { normal = [mean, std] } (optional min, max), \
                             { lognormal = [mu, sigma] }, { choice = [v1, v2, ...] } or { perturb = s }";
        let t = v.as_table().ok_or_else(|| format!("a distribution is a table: {FORMS}"))?;
        let pair = |key: &str| -> std::result::Result<(f64, f64), String> {
            let a = t[key]
                .as_array()
                .filter(|a| a.len() == 2)
                .ok_or_else(|| format!("`{key}` takes two numbers"))?;
            let num = |x: &toml::Value| {
                x.as_float().or_else(|| x.as_integer().map(|i| i as f64)).filter(|f| f.is_finite())
            };
            match (num(&a[0]), num(&a[1])) {
                (Some(x), Some(y)) => Ok((x, y)),
                _ => Err(format!("`{key}` takes two finite numbers")),
            }
        };
        let opt = |key: &str| -> std::result::Result<Option<f64>, String> {
            match t.get(key) {
                None => Ok(None),
                Some(x) => x
                    .as_float()
                    .or_else(|| x.as_integer().map(|i| i as f64))
                    .filter(|f| f.is_finite())
                    .map(Some)
                    .ok_or_else(|| format!("`{key}` must be a finite number")),
            }
        };
        let allowed: &[&str] = if t.contains_key("normal") { &["normal", "min", "max"] } else { &[] };
        let kinds: Vec<&str> = ["uniform", "normal", "lognormal", "choice", "perturb"]
            .into_iter()
            .filter(|k| t.contains_key(*k))
            .collect();
        let [kind] = kinds[..] else {
            return Err(format!("give exactly one distribution: {FORMS}"));
        };
        if let Some(extra) = t.keys().find(|k| k.as_str() != kind && !allowed.contains(&k.as_str())) {
            return Err(format!("unknown key `{extra}` in a `{kind}` distribution"));
        }
        let d = match kind {
            "uniform" => {
                let (lo, hi) = pair("uniform")?;
                if lo > hi {
                    return Err(format!("uniform = [{lo}, {hi}]: the lower bound is above the upper"));
                }
                Distribution::Uniform { lo, hi }
            }
            "normal" => {
                let (mean, std) = pair("normal")?;
                let (min, max) = (opt("min")?, opt("max")?);
                if std <= 0.0 {
                    return Err(format!("normal = [{mean}, {std}]: the standard deviation must be positive"));
                }
                if let (Some(a), Some(b)) = (min, max) {
                    if a >= b {
                        return Err(format!("normal: min ({a}) must be below max ({b})"));
                    }
                }
                let d = Distribution::Normal { mean, std, min, max };
                // A truncation far in a tail leaves no probability to sample from.
                let (pa, pb) = d.truncation();
                if pb - pa < 1e-12 {
                    return Err(format!(
                        "normal: [min, max] holds almost no probability of N({mean}, {std})"
                    ));
                }
                d
            }
            "lognormal" => {
                let (mu, sigma) = pair("lognormal")?;
                if sigma <= 0.0 {
                    return Err(format!("lognormal = [{mu}, {sigma}]: sigma must be positive"));
                }
                Distribution::LogNormal { mu, sigma }
            }
            "choice" => {
                let a = t["choice"]
                    .as_array()
                    .filter(|a| !a.is_empty())
                    .ok_or("`choice` takes a non-empty list")?;
                Distribution::Choice(a.clone())
            }
            _ => {
                let s =
                    opt("perturb")?.filter(|s| *s >= 0.0).ok_or("`perturb` takes a non-negative number")?;
                Distribution::Perturb { s }
            }
        };
        Ok(d)
    }

    /// CDF values of the truncation bounds of a normal (0 and 1 when untruncated).
    fn truncation(&self) -> (f64, f64) {
        match self {
            Distribution::Normal { mean, std, min, max } => {
                let n = Normal::new(*mean, *std).expect("checked at parse");
                (min.map_or(0.0, |a| n.cdf(a)), max.map_or(1.0, |b| n.cdf(b)))
            }
            _ => (0.0, 1.0),
        }
    }

    /// The value at unit sample `u` in (0, 1): the quantile function.
    pub(crate) fn quantile(&self, u: f64) -> Draw {
        match self {
            Distribution::Uniform { lo, hi } => Draw::Number(lo + (hi - lo) * u),
            Distribution::Normal { mean, std, min, max } => {
                let n = Normal::new(*mean, *std).expect("checked at parse");
                let (pa, pb) = self.truncation();
                let x = n.inverse_cdf(pa + (pb - pa) * u);
                // Rounding in the CDF may step a hair outside the bounds.
                Draw::Number(x.clamp(min.unwrap_or(f64::MIN), max.unwrap_or(f64::MAX)))
            }
            Distribution::LogNormal { mu, sigma } => {
                Draw::Number((mu + sigma * Normal::standard().inverse_cdf(u)).exp())
            }
            Distribution::Choice(vals) => {
                let k = ((u * vals.len() as f64) as usize).min(vals.len() - 1);
                Draw::Value(vals[k].clone())
            }
            Distribution::Perturb { s } => Draw::Offset(s * (2.0 * u - 1.0)),
        }
    }
}

/// How the unit samples of an ensemble are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Design {
    /// Independent uniform draws.
    MonteCarlo,
    /// One draw in each of `n` equal strata per variable, the strata paired at random.
    LatinHypercube,
    /// Saltelli's scheme: per base sample j, the rows A_j, AB_j^(1..k), B_j (k + 2 runs), in
    /// the order SALib's `saltelli`/`sobol` sampler writes them without second-order terms.
    Sobol,
}

impl Design {
    /// Runs per base sample for `k` variables.
    pub(crate) fn runs_per_sample(self, k: usize) -> usize {
        match self {
            Design::Sobol => k + 2,
            _ => 1,
        }
    }
}

/// The unit-hypercube points of one ensemble: `samples` base samples of `dims` variables.
#[derive(Debug, Clone)]
pub(crate) struct Sampler {
    design: Design,
    samples: usize,
    dims: usize,
    seed: u64,
    /// Latin hypercube: the stratum of sample j in dimension d at `perm[d * samples + j]`.
    perm: Vec<u32>,
}

impl Sampler {
    pub fn new(design: Design, samples: usize, dims: usize, seed: u64) -> Sampler {
        let mut perm = Vec::new();
        if design == Design::LatinHypercube {
            perm.reserve(samples * dims);
            for d in 0..dims {
                // Streams from 2^63 up are the permutations'; the samples use 0, 1, 2, ...
                let mut rng = stream(seed, (1 << 63) + d as u64);
                let start = perm.len();
                perm.extend(0..samples as u32);
                // Fisher-Yates, written out so the order does not depend on a library's shuffle.
                for i in (1..samples).rev() {
                    let j = rng.random_range(0..=i);
                    perm.swap(start + i, start + j);
                }
            }
        }
        Sampler { design, samples, dims, seed, perm }
    }

    pub fn design(&self) -> Design {
        self.design
    }

    /// Number of runs: samples x runs per sample.
    pub fn runs(&self) -> usize {
        self.samples * self.design.runs_per_sample(self.dims)
    }

    /// The unit point of run `r` (0 <= r < runs()), each coordinate in (0, 1).
    pub fn point(&self, r: usize) -> Vec<f64> {
        let k = self.dims;
        match self.design {
            Design::MonteCarlo => {
                let mut rng = stream(self.seed, r as u64);
                (0..k).map(|_| open_unit(rng.random::<f64>())).collect()
            }
            Design::LatinHypercube => {
                let mut rng = stream(self.seed, r as u64);
                (0..k)
                    .map(|d| {
                        let stratum = self.perm[d * self.samples + r] as f64;
                        open_unit((stratum + rng.random::<f64>()) / self.samples as f64)
                    })
                    .collect()
            }
            Design::Sobol => {
                let (j, row) = (r / (k + 2), r % (k + 2));
                let a = |d: usize| sobol(j, d, self.seed);
                let b = |d: usize| sobol(j, k + d, self.seed);
                match row {
                    0 => (0..k).map(a).collect(),
                    x if x == k + 1 => (0..k).map(b).collect(),
                    i => (0..k).map(|d| if d == i - 1 { b(d) } else { a(d) }).collect(),
                }
            }
        }
    }
}

/// One ChaCha8 stream per (seed, index): the key from the seed, the stream number the index.
fn stream(seed: u64, index: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    rng
}

/// Keeps u off 0 (rand's f64 is in [0, 1)) so unbounded quantiles stay finite.
fn open_unit(u: f64) -> f64 {
    if u <= 0.0 {
        f64::EPSILON / 2.0
    } else {
        u
    }
}

/// The study's 64-bit seed as sobol_burley's 32-bit scramble seed: mixed (SplitMix64's
/// finalizer) before it is cut, so that seeds that differ only above bit 32 give other designs
/// (folding the halves, `seed ^ seed >> 32`, gave 0 and 2^32 + 1 one design).
fn scramble_seed(seed: u64) -> u32 {
    let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 32) as u32
}

/// Coordinate `d` of Sobol' point `j`, moved to the centre of its 2^-24 cell: sobol_burley
/// returns f32 values in [0, 1), and the centre keeps them off 0 and symmetric.
fn sobol(j: usize, d: usize, seed: u64) -> f64 {
    let u = sobol_burley::sample(j as u32, d as u32, scramble_seed(seed)) as f64;
    let cells = (1u32 << 24) as f64;
    ((u * cells).floor() + 0.5) / cells
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seeds that differ only above bit 32 scramble differently (issue 32 item 10).
    #[test]
    fn seeds_apart_above_bit_32_give_other_designs() {
        for (a, b) in [(0u64, (1u64 << 32) + 1), (7, 7 + (5u64 << 40)), (1, 1u64 << 32 | 1)] {
            assert_ne!(scramble_seed(a), scramble_seed(b), "{a} {b}");
            assert_ne!(sobol(3, 0, a), sobol(3, 0, b));
        }
    }

    fn number(d: Draw) -> f64 {
        match d {
            Draw::Number(x) | Draw::Offset(x) => x,
            Draw::Value(v) => v.as_float().unwrap(),
        }
    }

    #[test]
    fn points_are_a_function_of_seed_and_index_only() {
        for design in [Design::MonteCarlo, Design::LatinHypercube, Design::Sobol] {
            let s = Sampler::new(design, 64, 3, 7);
            let again = Sampler::new(design, 64, 3, 7);
            let other = Sampler::new(design, 64, 3, 8);
            for r in (0..s.runs()).rev() {
                assert_eq!(s.point(r), again.point(r), "{design:?} run {r}");
            }
            assert_ne!(s.point(1), other.point(1), "{design:?}: the seed changes the points");
            assert!((0..s.runs()).flat_map(|r| s.point(r)).all(|u| u > 0.0 && u < 1.0));
        }
    }

    #[test]
    fn a_latin_hypercube_has_one_point_in_every_stratum_of_every_dimension() {
        let n = 50;
        let s = Sampler::new(Design::LatinHypercube, n, 4, 3);
        for d in 0..4 {
            let mut strata: Vec<usize> = (0..n).map(|r| (s.point(r)[d] * n as f64) as usize).collect();
            strata.sort();
            assert_eq!(strata, (0..n).collect::<Vec<_>>(), "dimension {d}");
        }
    }

    #[test]
    fn saltelli_rows_take_column_i_from_b_and_the_rest_from_a() {
        let k = 3;
        let s = Sampler::new(Design::Sobol, 8, k, 1);
        assert_eq!(s.runs(), 8 * (k + 2));
        for j in 0..8 {
            let a = s.point(j * (k + 2));
            let b = s.point(j * (k + 2) + k + 1);
            for i in 0..k {
                let ab = s.point(j * (k + 2) + 1 + i);
                for d in 0..k {
                    assert_eq!(ab[d], if d == i { b[d] } else { a[d] });
                }
            }
        }
    }

    #[test]
    fn quantiles_match_closed_forms() {
        let u = Distribution::Uniform { lo: 2.0, hi: 4.0 };
        assert_eq!(number(u.quantile(0.25)), 2.5);
        let n = Distribution::Normal { mean: 1.0, std: 2.0, min: None, max: None };
        // Phi^-1(0.975) = 1.959963984540054.
        assert!((number(n.quantile(0.975)) - (1.0 + 2.0 * 1.959963984540054)).abs() < 1e-9);
        let t = Distribution::Normal { mean: 0.0, std: 1.0, min: Some(0.0), max: None };
        // Half-normal: the median is Phi^-1(0.75) = 0.6744897501960817.
        assert!((number(t.quantile(0.5)) - 0.6744897501960817).abs() < 1e-9);
        let l = Distribution::LogNormal { mu: 0.5, sigma: 0.3 };
        assert!((number(l.quantile(0.5)) - 0.5f64.exp()).abs() < 1e-12);
        let p = Distribution::Perturb { s: 1e-12 };
        assert_eq!(number(p.quantile(0.0)), -1e-12);
        let c = Distribution::Choice(vec![1.into(), 2.into(), 3.into()]);
        assert_eq!(c.quantile(0.99), Draw::Value(3.into()));
        assert_eq!(c.quantile(0.34), Draw::Value(2.into()));
    }

    #[test]
    fn bad_distributions_are_refused_with_a_reason() {
        let parse = |s: &str| Distribution::from_toml(&toml::from_str::<toml::Table>(s).unwrap()["d"]);
        assert!(parse("d = { uniform = [2, 1] }").unwrap_err().contains("lower bound"));
        assert!(parse("d = { normal = [0, -1] }").unwrap_err().contains("standard deviation"));
        assert!(parse("d = { normal = [0, 1], min = 40 }").unwrap_err().contains("no probability"));
        assert!(parse("d = { uniform = [0, 1], normal = [0, 1] }").unwrap_err().contains("exactly one"));
        assert!(parse("d = { uniform = [0, 1], min = 0 }").unwrap_err().contains("unknown key `min`"));
        assert!(parse("d = { choice = [] }").unwrap_err().contains("non-empty"));
        assert!(parse("d = 3").unwrap_err().contains("table"));
        assert!(parse("d = { perturb = 1e-12 }").is_ok());
    }
}

//! Sensors of the controller (docs/model.md, sensors): seeded noise, the inductive-probe set, and the
//! Hall-pulse speed estimator.

use std::collections::VecDeque;
use std::f64::consts::TAU;

use serde::{Deserialize, Serialize};

use crate::params::{check, Bounds, Choice, Param, ParamError};

/// SplitMix64 (Steele, Lea & Flood 2014), with Box–Muller for Gaussian values.
///
/// Written here rather than taken from `rand`: its whole state is one `u64`, so `Clone` and serde
/// snapshot it exactly (FMU get/set state), its stream can never change with a crate upgrade
/// (`rand` does not promise value stability of its distributions), and a Gaussian would need
/// `rand_distr` as well.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// Generator for `seed`; different seeds give unrelated streams.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// Next 64 random bits.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`, 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box–Muller; the second value is dropped to keep the state one word).
    pub(crate) fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]: ln is finite
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
    }
}

/// Inductive-probe set (docs/model.md, sensors; seed eqs. 99–101): two probes per axis, on opposite sides.
///
/// Along x the probe on the +x side reads the distance `mount + r₀ − (x − offset)` and the one
/// on −x reads `mount + r₀ + (x − offset)` (`mount` = distance at the nearest disc position,
/// `x = r₀ + offset`). Each reading is linear inside `[lin_min, lin_max]` and saturates outside,
/// then gets its own Gaussian noise (std dev `noise`). The axis estimate is half the difference of
/// the pair (the seed averages the two normalised readings), so it is exact while both probes are
/// linear and under-reads when the far probe saturates (the rig's far side of the orbit).
/// `offset` is the zero error of the set (its centre sits at `(offset, offset)`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProbeParams {
    /// Use the probe model (otherwise x and y are read directly).
    pub enabled: bool,
    /// Lower end of the linear range, m (1.75 mm).
    pub lin_min: f64,
    /// Upper end of the linear range, m (6 mm).
    pub lin_max: f64,
    /// Probe distance at the nearest disc position, m (1.75 mm).
    pub mount: f64,
    /// Zero error of the probe set along each axis, m.
    pub offset: f64,
    /// Std dev of each probe's Gaussian noise, m.
    pub noise: f64,
}

/// The probe model's parameters as data (the controller FMU declares them).
impl ProbeParams {
    /// Declaration of [`Self::lin_min`], m.
    pub const LIN_MIN: Param = Param::new("probe.lin_min", "m", Bounds::NON_NEGATIVE);
    /// Also > probe.lin_min (checked in `validate`).
    pub const LIN_MAX: Param = Param::new("probe.lin_max", "m", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::mount`], m.
    pub const MOUNT: Param = Param::new("probe.mount", "m", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::offset`], m (either sign).
    pub const OFFSET: Param = Param::new("probe.offset", "m", Bounds::FINITE);
    /// Declaration of [`Self::noise`], std dev per probe, m.
    pub const NOISE: Param = Param::new("probe.noise", "m", Bounds::NON_NEGATIVE);
}

impl Default for ProbeParams {
    fn default() -> Self {
        Self { enabled: false, lin_min: 1.75e-3, lin_max: 6e-3, mount: 1.75e-3, offset: 0.0, noise: 0.0 }
    }
}

impl ProbeParams {
    /// Refuse values outside their ranges.
    pub(crate) fn validate(&self) -> Result<(), ParamError> {
        Self::LIN_MIN.check(self.lin_min)?;
        Self::LIN_MAX.check(self.lin_max)?;
        let above = self.lin_max > self.lin_min;
        check("probe.lin_max", self.lin_max, above, format!("> probe.lin_min = {}", self.lin_min))?;
        Self::MOUNT.check(self.mount)?;
        Self::OFFSET.check(self.offset)?;
        Self::NOISE.check(self.noise)?;
        Ok(())
    }

    /// Axis estimate from the probe pair at true coordinate `c` (gap `r0`).
    pub(crate) fn axis(&self, c: f64, r0: f64, rng: &mut SplitMix64) -> f64 {
        let u = c - self.offset;
        let mut read = |d: f64| {
            let n = if self.noise > 0.0 { self.noise * rng.normal() } else { 0.0 };
            d.clamp(self.lin_min, self.lin_max) + n
        };
        let plus = read(self.mount + r0 - u);
        let minus = read(self.mount + r0 + u);
        0.5 * (minus - plus)
    }
}

/// How a speed reading is made from the Hall pulses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SpeedEstimator {
    /// The rig: count samples between pulse edges, `Ω = 2π Δe / (n_mag · n · Ts)` (docs/model.md, departures:
    /// eq. 102 corrected); quantised (20 or 25 Hz at 23 Hz, Ts = 10 ms, one magnet).
    #[default]
    SampleCount,
    /// A counter-timed edge: the crossing instant is interpolated linearly between the two samples
    /// around it (exact at constant speed), `Ω = 2π Δe / (n_mag · Δt_edges)`.
    EdgeTiming,
    /// The rig's sampled pulse times (as `SampleCount`) through the tracking filter
    /// (docs/model.md, sensors) instead of the moving average.
    TrackSampleCount,
    /// The interpolated pulse times (as `EdgeTiming`) through the tracking filter.
    TrackEdgeTiming,
}

impl Choice for SpeedEstimator {
    const NAME: &'static str = "estimator";
    const ALL: &'static [(Self, &'static str)] = &[
        (Self::SampleCount, "sample count"),
        (Self::EdgeTiming, "edge timing"),
        (Self::TrackSampleCount, "sample count, tracking filter"),
        (Self::TrackEdgeTiming, "edge timing, tracking filter"),
    ];
}

impl SpeedEstimator {
    /// The pulse times are the interpolated crossings (else the samples the edges are seen at).
    pub fn edge_timed(self) -> bool {
        matches!(self, Self::EdgeTiming | Self::TrackEdgeTiming)
    }

    /// The estimate comes from the tracking filter (else from the moving average).
    pub(crate) fn tracking(self) -> bool {
        matches!(self, Self::TrackSampleCount | Self::TrackEdgeTiming)
    }
}

/// Tracking filter on the Hall pulse times (docs/model.md, sensors: tracking filter): a Kalman
/// filter with state (φ, ω), the shaft angle relative to the last pulse's and the speed.
///
/// Noise model, per pulse interval Δ (the measured time between two pulses) with angle
/// increment Δφ = 2π Δe / n_mag:
/// * process: the speed is driven by white noise of spectral density `q` (rad²/s³, the
///   continuous white-noise acceleration model): Q = q [[Δ³/3, Δ²/2], [Δ²/2, Δ]];
/// * the relative error `speed_noise` of each measured interval (the same error that the moving
///   average's readings get) shifts the pulse's time stamp: a random walk of the angle,
///   variance (speed_noise · Δφ)² added to Q₀₀;
/// * measurement: the pulse's angle is known (a magnet boundary), its time stamp is quantised to
///   the sample it is seen at (uniform over Ts: angle error variance ω² Ts²/12) or interpolated
///   (`EdgeTiming`: no quantisation; a floor of 1e-12 rad² keeps S > 0).
///
/// The first reading initialises it (ω = the reading, with the two-point covariance); every
/// later pulse is one predict and update. The estimate is max(ω, 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Track {
    /// Angle since the last pulse (rad) and speed (rad/s).
    phi: f64,
    omega: f64,
    /// Covariance [[P00, P01], [P01, P11]].
    p00: f64,
    p01: f64,
    p11: f64,
}

impl Track {
    /// Measurement noise of a time stamp, rad², at speed `omega`.
    fn r(omega: f64, quantum: f64) -> f64 {
        (omega * omega * quantum * quantum / 12.0).max(1e-12)
    }

    /// The filter after its first reading `w` over the interval `dt` (two pulses).
    fn start(w: f64, dt: f64, dphi: f64, quantum: f64, speed_noise: f64) -> Self {
        let r = Self::r(w, quantum);
        let rw = (speed_noise * dphi).powi(2);
        Self { phi: 0.0, omega: w, p00: r, p01: r / dt, p11: (2.0 * r + rw) / (dt * dt) }
    }

    /// One pulse `dt` after the last (measured), the angle having advanced by `dphi`.
    fn update(&mut self, dt: f64, dphi: f64, q: f64, quantum: f64, speed_noise: f64) {
        // Predict.
        let phi = self.phi + self.omega * dt;
        let (d2, d3) = (dt * dt, dt * dt * dt);
        let p00 =
            self.p00 + 2.0 * dt * self.p01 + d2 * self.p11 + q * d3 / 3.0 + (speed_noise * dphi).powi(2);
        let p01 = self.p01 + dt * self.p11 + q * d2 / 2.0;
        let p11 = self.p11 + q * dt;
        // Update with the pulse's angle.
        let s = p00 + Self::r(self.omega, quantum);
        let (k0, k1) = (p00 / s, p01 / s);
        let y = dphi - phi;
        self.phi = phi + k0 * y - dphi; // re-referenced to this pulse
        self.omega += k1 * y;
        self.p00 = (1.0 - k0) * p00;
        self.p01 = (1.0 - k0) * p01;
        self.p11 = p11 - k1 * p01;
    }

    /// The speed estimate, rad/s (>= 0: a Hall sensor does not know the sense).
    pub(crate) fn estimate(&self) -> f64 {
        self.omega.max(0.0)
    }
}

/// Hall-pulse speed estimator with its moving average.
///
/// The pulse is derived from the sampled shaft angle: the edge count is
/// `e = floor(θ · n_mag / 2π)`, an edge is seen at the first sample where `e` changed (either
/// direction: a Hall sensor does not know the sense, so readings are >= 0). The first edge only
/// starts the timing; each later edge gives one reading. The estimate is the mean of the last
/// `avg_len` readings (of those there are, after a start or reset; 0 when there are none).
/// Zero speed: when no edge has been seen for longer than `2π / (n_mag · ω_min)` (the true speed
/// must then be below `ω_min`) the readings are dropped and the estimate is exactly 0, which is
/// the seed's `Ω_meas == 0`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct HallSpeed {
    /// Previous sample: (time, angle, edge count).
    prev: Option<(f64, f64, i64)>,
    /// Last edge: (sample index it was seen at, crossing instant).
    last_edge: Option<(i64, f64)>,
    readings: VecDeque<f64>,
    last_reading: f64,
    /// Hall edges seen since the start.
    edges: i64,
    /// Tracking filter (tracking estimators), from the first reading on.
    track: Option<Track>,
}

/// Configuration the estimator needs at each sample.
pub(crate) struct HallConfig {
    pub magnets: u32,
    pub ts: f64,
    pub avg_len: usize,
    pub omega_min: f64,
    pub estimator: SpeedEstimator,
    /// Relative std dev of each reading's Gaussian noise.
    pub speed_noise: f64,
    /// Tracking filter: spectral density of the white speed noise, rad²/s³.
    pub track_q: f64,
}

impl HallSpeed {
    /// Estimator with no history.
    pub(crate) fn new(avg_len: usize) -> Self {
        Self {
            prev: None,
            last_edge: None,
            readings: VecDeque::with_capacity(avg_len),
            last_reading: 0.0,
            edges: 0,
            track: None,
        }
    }

    /// Process sample `k` at time `t` with shaft angle `theta`.
    pub(crate) fn sample(&mut self, c: &HallConfig, k: i64, t: f64, theta: f64, rng: &mut SplitMix64) {
        let m = f64::from(c.magnets);
        // Saturating throughout: a huge or wild angle (1e300, or +-1e12 alternating) must give a
        // count that stops at the maximum, never one that wraps round to a negative or small one.
        let e = (theta * m / TAU).floor() as i64;
        if let Some((t0, th0, e0)) = self.prev {
            if e != e0 {
                let crossed = e.abs_diff(e0);
                self.edges = self.edges.saturating_add(i64::try_from(crossed).unwrap_or(i64::MAX));
                // Angle of the boundary crossed last: e (upward) or e0 (downward).
                let edge_angle = TAU * e.max(e0) as f64 / m;
                let frac = ((edge_angle - th0) / (theta - th0)).clamp(0.0, 1.0);
                let t_cross = t0 + (t - t0) * frac;
                if let Some((k_last, t_last)) = self.last_edge {
                    let dt =
                        if c.estimator.edge_timed() { t_cross - t_last } else { (k - k_last) as f64 * c.ts };
                    if dt > 0.0 {
                        let dphi = TAU * crossed as f64 / m;
                        let mut w = dphi / dt;
                        if c.speed_noise > 0.0 {
                            w = (w * (1.0 + c.speed_noise * rng.normal())).max(0.0);
                        }
                        if self.readings.len() == c.avg_len {
                            self.readings.pop_front();
                        }
                        self.readings.push_back(w);
                        self.last_reading = w;
                        if c.estimator.tracking() {
                            self.track_reading(c, w, dphi);
                        }
                    }
                }
                self.last_edge = Some((k, t_cross));
            } else if let Some((k_last, _)) = self.last_edge {
                if (k - k_last) as f64 * c.ts > TAU / (m * c.omega_min) {
                    self.readings.clear();
                    self.last_edge = None;
                    self.last_reading = 0.0;
                    self.track = None;
                }
            }
        }
        self.prev = Some((t, theta, e));
    }

    /// The tracking filter's step for a reading `w` (noise included) over an angle `dphi`: the
    /// measured interval is dphi / w, so the filter sees what the moving average sees.
    fn track_reading(&mut self, c: &HallConfig, w: f64, dphi: f64) {
        if w <= 0.0 {
            // An interval measured as infinite (huge noise): start again from the next reading.
            self.track = None;
            return;
        }
        let dt = dphi / w;
        let quantum = if c.estimator.edge_timed() { 0.0 } else { c.ts };
        match &mut self.track {
            None => self.track = Some(Track::start(w, dt, dphi, quantum, c.speed_noise)),
            Some(f) => f.update(dt, dphi, c.track_q, quantum, c.speed_noise),
        }
    }

    /// The speed estimate, rad/s (0 with no reading): the moving average of the readings, or
    /// the tracking filter's.
    pub(crate) fn estimate(&self) -> f64 {
        if let Some(f) = &self.track {
            return f.estimate();
        }
        if self.readings.is_empty() {
            0.0
        } else {
            self.readings.iter().sum::<f64>() / self.readings.len() as f64
        }
    }

    /// Hall edges seen since the start.
    pub(crate) fn edges(&self) -> i64 {
        self.edges
    }

    /// The newest single reading, rad/s (0 before the first and after a zero-speed reset).
    pub(crate) fn last_reading(&self) -> f64 {
        self.last_reading
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 19: the edge count saturates. Angles of +-1e300 cross more edges than an i64
    /// holds; the old `e - e0` wrapped to a count of 1 per sample (or panicked with overflow
    /// checks on). Now the count sits at i64::MAX and stays there.
    #[test]
    fn edge_count_saturates_on_wild_angles() {
        let cfg = HallConfig {
            magnets: 4,
            ts: 0.01,
            avg_len: 3,
            omega_min: 1.0,
            estimator: SpeedEstimator::EdgeTiming,
            speed_noise: 0.0,
            track_q: 100.0,
        };
        let mut rng = SplitMix64::new(1);
        let mut h = HallSpeed::new(cfg.avg_len);
        let mut last = 0;
        for k in 0..6 {
            let theta = if k % 2 == 0 { 1e300 } else { -1e300 };
            h.sample(&cfg, k, k as f64 * cfg.ts, theta, &mut rng);
            assert!(h.edges() >= last, "the count went down at sample {k}: {} < {last}", h.edges());
            last = h.edges();
            assert!(h.estimate().is_finite() && h.estimate() >= 0.0, "{}", h.estimate());
        }
        assert_eq!(h.edges(), i64::MAX);
    }
}

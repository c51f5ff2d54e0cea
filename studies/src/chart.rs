//! What every chart shares, below the plots that draw them (`plots.rs`, `ensemble_plots.rs`,
//! `legend.rs`): the drawing result type, the font, and nice axis ticks with their labels.

/// The result of drawing with plotters (its errors are boxed by backend).
pub(crate) type Res<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// The font family of every label.
pub(crate) const FONT: &str = "sans-serif";

/// "Nice" tick positions (steps of 1, 2, 2.5 or 5 times a power of ten) inside [lo, hi], and
/// the step.
pub(crate) fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, f64) {
    let span = hi - lo;
    if !span.is_finite() || span <= 0.0 {
        return (vec![lo], 1.0);
    }
    let mag = 10f64.powf((span / target as f64).log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= target as f64)
        .unwrap_or(10.0 * mag);
    let mut ticks = Vec::new();
    let mut k = (lo / step).ceil();
    while k * step <= hi + 1e-9 * step {
        // Zero exactly, not -0 or 1e-17.
        let t = k * step;
        ticks.push(if (t / step).abs() < 1e-9 { 0.0 } else { t });
        k += 1.0;
    }
    (ticks, step)
}

/// Tick label of `x` on an axis with ticks `step` apart whose values reach `max_abs`.
pub(crate) fn tick_label(x: f64, step: f64, max_abs: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&max_abs) {
        let s = format!("{x:.2e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') { m.trim_end_matches('0').trim_end_matches('.') } else { m };
        return format!("{m}e{e}");
    }
    let d = (0..=9)
        .find(|d| {
            let s = step * 10f64.powi(*d);
            (s - s.round()).abs() < 1e-6 * s.max(1.0)
        })
        .unwrap_or(6);
    format!("{x:.*}", d as usize)
}

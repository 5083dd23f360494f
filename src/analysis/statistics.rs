//! Small statistics used by the plug analysis: mean, spread, least-squares line,
//! periodic mean, and start-up transient detection (MSER).

use std::f64::consts::PI;

/// Arithmetic mean; `None` for an empty slice.
pub fn mean(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        None
    } else {
        Some(values.iter().sum::<f64>() / values.len() as f64)
    }
}

/// Sample standard deviation (divisor `n - 1`); 0 for fewer than two values.
pub fn standard_deviation(values: &[f64]) -> f64 {
    let n = values.len();
    if n < 2 {
        return 0.0;
    }
    let m = values.iter().sum::<f64>() / n as f64;
    let ss: f64 = values.iter().map(|v| (v - m) * (v - m)).sum();
    (ss / (n - 1) as f64).sqrt()
}

/// Least-squares line `y = slope x + intercept`; `None` with fewer than two points or
/// all `x` equal. Centred sums, so large offsets in `x` or `y` cost no precision.
pub fn linear_fit(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    assert_eq!(x.len(), y.len(), "one y per x");
    let n = x.len();
    if n < 2 {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n as f64;
    let my = y.iter().sum::<f64>() / n as f64;
    let mut sxx = 0.0;
    let mut sxy = 0.0;
    for (xi, yi) in x.iter().zip(y) {
        sxx += (xi - mx) * (xi - mx);
        sxy += (xi - mx) * (yi - my);
    }
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    Some((slope, my - slope * mx))
}

/// Mean position on a circle of circumference `period`, in `[0, period)`:
/// `period / (2 pi) atan2(<sin theta>, <cos theta>)`. `None` if empty or the points
/// are spread evenly (no defined mean direction).
pub fn periodic_mean(values: &[f64], period: f64) -> Option<f64> {
    let (mut s, mut c) = (0.0, 0.0);
    for v in values {
        let theta = 2.0 * PI * v / period;
        s += theta.sin();
        c += theta.cos();
    }
    if values.is_empty() || s.hypot(c) <= 1e-12 * values.len() as f64 {
        return None;
    }
    Some((period * s.atan2(c) / (2.0 * PI)).rem_euclid(period))
}

/// Start-up transient length by the Marginal Standard Error Rule (White 1997, "An
/// effective truncation heuristic for bias reduction in simulation output", Simulation
/// 69): the truncation `d` minimising `MSER(d) = sum_{i >= d} (x_i - mean_d)^2 / (n - d)^2`
/// over `d <= n / 2`. Returns the number of leading values to discard (0 if `n < 4`).
pub fn mser_truncation(series: &[f64]) -> usize {
    let n = series.len();
    if n < 4 {
        return 0;
    }
    // Shift by the series mean so the running sums of squares keep their precision.
    let shift = series.iter().sum::<f64>() / n as f64;
    let (mut s1, mut s2) = (0.0, 0.0);
    let mut best = (f64::INFINITY, 0);
    for d in (0..n).rev() {
        let x = series[d] - shift;
        s1 += x;
        s2 += x * x;
        let m = (n - d) as f64;
        if d <= n / 2 {
            let ss = (s2 - s1 * s1 / m).max(0.0);
            let value = ss / (m * m);
            if value <= best.0 {
                best = (value, d);
            }
        }
    }
    best.1
}

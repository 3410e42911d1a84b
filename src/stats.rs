//! The statistics every output of gearsim uses, defined once: numpy's
//! default percentile rule and the Wilson score interval of a proportion.
//! The summaries, the cells of an operating map, the Sobol intervals, the
//! check at dt/2 and the plots all take them from here.

/// The normal quantile of a two-sided 95 % interval (the Wilson interval's z,
/// and the check's confidence intervals).
pub const WILSON_Z95: f64 = 1.959963984540054;

/// The 95 % Wilson score interval of `k` successes in `n` trials, within
/// [0, 1]; `None` for n = 0.
pub fn wilson_interval(k: u64, n: u64) -> Option<(f64, f64)> {
    if n == 0 {
        return None;
    }
    let n = n as f64;
    let p = k as f64 / n;
    let z2 = WILSON_Z95 * WILSON_Z95;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = WILSON_Z95 / denom * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    Some(((centre - half).max(0.0), (centre + half).min(1.0)))
}

/// numpy's `_lerp(a, b, t)`: a + t (b - a), taken from the nearer end.
pub fn lerp(a: f64, b: f64, t: f64) -> f64 {
    let d = b - a;
    if t >= 0.5 {
        b - d * (1.0 - t)
    } else {
        a + d * t
    }
}

/// The ranks (0-based) and weight of percentile `p` (0..=100) of `n >= 1`
/// values under numpy's default rule (method "linear"): h = (n - 1) p / 100,
/// ranks floor(h) and floor(h) + 1 (the last rank at most), weight h - floor(h).
pub fn percentile_ranks(n: u64, p: f64) -> (u64, u64, f64) {
    let h = (n - 1) as f64 * (p / 100.0);
    let i = h.floor();
    let lo = (i as u64).min(n - 1);
    (lo, (lo + 1).min(n - 1), h - i)
}

/// The `q`-quantile (0..=1) of `sorted` (ascending, finite) by
/// [`percentile_ranks`] and [`lerp`], as `numpy.quantile(x, q)`; `None` for
/// an empty slice.
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let (lo, hi, t) = percentile_ranks(sorted.len() as u64, 100.0 * q.clamp(0.0, 1.0));
    Some(lerp(sorted[lo as usize], sorted[hi as usize], t))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_as_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.0), Some(1.0));
        assert_eq!(quantile(&v, 0.5), Some(3.0));
        assert_eq!(quantile(&v, 1.0), Some(5.0));
        // numpy.quantile([1, 2, 3, 4, 5], 0.05) = 1.2
        assert!((quantile(&v, 0.05).unwrap() - 1.2).abs() < 1e-12);
        assert_eq!(quantile(&[7.0], 0.95), Some(7.0));
        assert_eq!(quantile(&[], 0.5), None);
        let (lo, hi, t) = percentile_ranks(5, 95.0);
        assert_eq!((lo, hi), (3, 4));
        assert!((t - 0.8).abs() < 1e-12);
    }

    /// Reference values from the closed form (e.g. Newcombe 1998, table I: 81/263).
    #[test]
    fn wilson_reference() {
        let (lo, hi) = wilson_interval(81, 263).unwrap();
        assert!(
            (lo - 0.2553).abs() < 1e-4 && (hi - 0.3662).abs() < 1e-4,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson_interval(0, 10).unwrap();
        assert_eq!(lo, 0.0);
        assert!((hi - 0.2775).abs() < 1e-4, "{hi}");
        let (lo, hi) = wilson_interval(10, 10).unwrap();
        assert!((lo - 0.7225).abs() < 1e-4, "{lo}");
        assert!((hi - 1.0).abs() < 1e-12, "{hi}");
        assert_eq!(wilson_interval(0, 0), None);
    }
}

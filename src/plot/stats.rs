//! The statistics the study plots draw: equal-count bins with their mean and
//! 5-95 % quantiles, and the proportion in each with its Wilson interval
//! (both rules from [`crate::stats`]).

use crate::stats::{quantile, wilson_interval};

/// One equal-count bin of (x, y) pairs.
#[derive(Clone, Debug, PartialEq)]
pub struct Bin {
    /// Mean x of the bin's members.
    pub x_mean: f64,
    /// Smallest and largest x in the bin.
    pub x_range: (f64, f64),
    /// Members in the bin.
    pub count: usize,
    /// Mean y.
    pub y_mean: f64,
    /// 5 % quantile of y.
    pub y_q05: f64,
    /// 95 % quantile of y.
    pub y_q95: f64,
}

/// Splits the pairs, sorted by x, into `min(bins, n)` groups whose sizes differ
/// by at most one, and summarises y in each. Pairs with a non-finite value are
/// left out.
pub fn equal_count_bins(xy: &[(f64, f64)], bins: usize) -> Vec<Bin> {
    let mut pts: Vec<(f64, f64)> = xy
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = pts.len();
    let bins = bins.min(n);
    (0..bins)
        .map(|b| {
            let chunk = &pts[b * n / bins..(b + 1) * n / bins];
            let count = chunk.len();
            let mut ys: Vec<f64> = chunk.iter().map(|p| p.1).collect();
            ys.sort_by(f64::total_cmp);
            Bin {
                x_mean: chunk.iter().map(|p| p.0).sum::<f64>() / count as f64,
                x_range: (chunk[0].0, chunk[count - 1].0),
                count,
                y_mean: ys.iter().sum::<f64>() / count as f64,
                y_q05: quantile(&ys, 0.05).unwrap_or(f64::NAN),
                y_q95: quantile(&ys, 0.95).unwrap_or(f64::NAN),
            }
        })
        .collect()
}

/// One equal-count bin of a proportion against x.
#[derive(Clone, Debug, PartialEq)]
pub struct ProportionBin {
    /// Mean x of the bin's members.
    pub x_mean: f64,
    /// Members in the bin.
    pub count: usize,
    /// Members with the property.
    pub successes: usize,
    /// successes / count.
    pub share: f64,
    /// 95 % Wilson interval.
    pub wilson95: (f64, f64),
}

/// The share of members with `flag` in `min(bins, n)` equal-count bins of x,
/// with its 95 % Wilson interval. Members with a non-finite x are left out.
pub fn proportion_bins(x_flag: &[(f64, bool)], bins: usize) -> Vec<ProportionBin> {
    let xy: Vec<(f64, f64)> = x_flag
        .iter()
        .map(|&(x, f)| (x, if f { 1.0 } else { 0.0 }))
        .collect();
    equal_count_bins(&xy, bins)
        .into_iter()
        .map(|b| {
            let successes = (b.y_mean * b.count as f64).round() as usize;
            ProportionBin {
                x_mean: b.x_mean,
                count: b.count,
                successes,
                share: successes as f64 / b.count as f64,
                wilson95: wilson_interval(successes as u64, b.count as u64).unwrap_or((0.0, 1.0)),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_have_equal_counts() {
        let xy: Vec<(f64, f64)> = (0..203).rev().map(|i| (i as f64, 2.0 * i as f64)).collect();
        let bins = equal_count_bins(&xy, 20);
        assert_eq!(bins.len(), 20);
        assert_eq!(bins.iter().map(|b| b.count).sum::<usize>(), 203);
        assert!(bins.iter().all(|b| b.count == 10 || b.count == 11));
        assert!(bins.windows(2).all(|w| w[0].x_mean < w[1].x_mean));
        for b in &bins {
            assert!((b.y_mean - 2.0 * b.x_mean).abs() < 1e-9);
            assert!(b.y_q05 <= b.y_mean && b.y_mean <= b.y_q95);
        }
        assert_eq!(equal_count_bins(&[(1.0, 2.0)], 20).len(), 1);
        assert!(equal_count_bins(&[], 20).is_empty());
        assert_eq!(
            equal_count_bins(&[(f64::NAN, 1.0), (1.0, 1.0)], 20).len(),
            1
        );
    }

    #[test]
    fn proportions() {
        let data: Vec<(f64, bool)> = (0..100).map(|i| (i as f64, i >= 50)).collect();
        let bins = proportion_bins(&data, 20);
        assert_eq!(bins.len(), 20);
        assert_eq!(bins[0].share, 0.0);
        assert_eq!(bins[19].share, 1.0);
        assert!(bins
            .iter()
            .all(|b| b.wilson95.0 <= b.share && b.share <= b.wilson95.1));
    }
}

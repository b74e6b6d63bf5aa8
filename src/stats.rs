//! Summary statistics of repeated runs.

/// Mean and sample standard deviation (0 for a single value).
pub fn mean_sd(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = if xs.len() > 1 {
        xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}

/// The mean of `xs` and a 95% percentile-bootstrap interval of it (2000 resamples drawn from a
/// fixed seed, so the same data give the same interval). A single value is its own interval.
pub fn mean_ci95(xs: &[f64]) -> (f64, f64, f64) {
    use rand::{Rng, SeedableRng};
    let n = xs.len();
    let mean = xs.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, mean, mean);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5EED);
    let mut means: Vec<f64> = (0..2000)
        .map(|_| (0..n).map(|_| xs[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    (mean, means[49], means[1949])
}

/// Pearson's correlation of paired samples; `None` when either has no spread (or fewer than
/// two pairs), where the correlation is undefined.
pub fn pearson(xs: &[f64], ys: &[f64]) -> Option<f64> {
    assert_eq!(xs.len(), ys.len(), "paired samples");
    let n = xs.len() as f64;
    if xs.len() < 2 {
        return None;
    }
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in xs.iter().zip(ys) {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx).powi(2);
        syy += (y - my).powi(2);
    }
    (sxx > 0.0 && syy > 0.0).then(|| (sxy / (sxx.sqrt() * syy.sqrt())).clamp(-1.0, 1.0))
}

/// Ranks from 1, ties given their mean rank.
pub fn ranks(xs: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..xs.len()).collect();
    order.sort_by(|&a, &b| xs[a].total_cmp(&xs[b]));
    let mut ranks = vec![0.0; xs.len()];
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && xs[order[end]] == xs[order[start]] {
            end += 1;
        }
        let mean_rank = (start + end + 1) as f64 / 2.0;
        for &k in &order[start..end] {
            ranks[k] = mean_rank;
        }
        start = end;
    }
    ranks
}

/// Spearman's rank correlation (Pearson's on mean ranks); `None` where undefined.
pub fn spearman(xs: &[f64], ys: &[f64]) -> Option<f64> {
    pearson(&ranks(xs), &ranks(ys))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn correlations_by_hand() {
        let close = |r: Option<f64>, expected: f64| (r.unwrap() - expected).abs() < 1e-12;
        let x = [1.0, 2.0, 3.0, 4.0];
        assert!(close(pearson(&x, &[2.0, 4.0, 6.0, 8.0]), 1.0));
        assert!(close(pearson(&x, &[-1.0, -2.0, -3.0, -4.0]), -1.0));
        assert_eq!(pearson(&x, &[5.0; 4]), None, "no spread, no correlation");
        // Monotone but not linear: Spearman 1, Pearson below 1.
        let y = [1.0, 8.0, 27.0, 64.0];
        assert!(close(spearman(&x, &y), 1.0));
        assert!(pearson(&x, &y).unwrap() < 0.99);
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
        // x = (1,2,3), y = (1,3,2): r = 0.5.
        assert!((pearson(&[1.0, 2.0, 3.0], &[1.0, 3.0, 2.0]).unwrap() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn the_bootstrap_interval_holds_the_mean_and_narrows_with_more_data() {
        let few = [1.0, 3.0, 2.0, 5.0, 4.0];
        let (m, lo, hi) = mean_ci95(&few);
        assert_eq!(m, 3.0);
        assert!(lo < m && m < hi && lo >= 1.0 && hi <= 5.0, "{lo} {hi}");
        let many: Vec<f64> = (0..20).flat_map(|_| few).collect();
        let (m2, lo2, hi2) = mean_ci95(&many);
        assert_eq!(m2, 3.0);
        assert!(hi2 - lo2 < hi - lo, "more data, narrower interval");
        assert_eq!(mean_ci95(&[7.0]), (7.0, 7.0, 7.0));
        assert_eq!(mean_ci95(&few), mean_ci95(&few), "fixed seed");
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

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

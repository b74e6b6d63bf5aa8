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

/// Permutations drawn by [`permutation_p_greater`] when the exact test would take more.
pub const PERMUTATIONS: usize = 20_000;

/// One-sided permutation test of "`a` is larger than `b`" on the difference of means: the
/// share of relabellings of the pooled values whose difference is at least the observed one.
/// Exact (every split) when there are at most [`PERMUTATIONS`] splits, else from that many
/// random relabellings drawn from a fixed seed, with the observed one counted in. `None`
/// when either sample is empty.
pub fn permutation_p_greater(a: &[f64], b: &[f64]) -> Option<f64> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let pooled: Vec<f64> = a.iter().chain(b).copied().collect();
    let (n, total) = (a.len(), pooled.len());
    let sum: f64 = pooled.iter().sum();
    let diff = |sum_a: f64| sum_a / n as f64 - (sum - sum_a) / (total - n) as f64;
    let observed = diff(a.iter().sum());
    // Ties within rounding count as "at least as large".
    let tolerance = 1e-9 * (1.0 + observed.abs());
    let splits = binomial(total, n);
    if splits.is_some_and(|s| s <= PERMUTATIONS as u128) && total < 64 {
        // Every n-subset of the pooled values as a bit mask, in increasing order (Gosper).
        let (mut at_least, mut count) = (0u64, 0u64);
        let mut members: u64 = (1u64 << n) - 1;
        while members < 1u64 << total {
            let sum_a: f64 = (0..total)
                .filter(|&k| members & (1 << k) != 0)
                .map(|k| pooled[k])
                .sum();
            count += 1;
            at_least += (diff(sum_a) >= observed - tolerance) as u64;
            let lowest = members & members.wrapping_neg();
            let ripple = members + lowest;
            members = (((ripple ^ members) >> 2) / lowest) | ripple;
        }
        return Some(at_least as f64 / count as f64);
    }
    use rand::SeedableRng;
    use rand::seq::SliceRandom;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x9E57);
    let mut shuffled = pooled;
    let mut at_least = 1usize;
    for _ in 0..PERMUTATIONS {
        shuffled.shuffle(&mut rng);
        let sum_a: f64 = shuffled[..n].iter().sum();
        at_least += (diff(sum_a) >= observed - tolerance) as usize;
    }
    Some(at_least as f64 / (PERMUTATIONS + 1) as f64)
}

/// Holm-Bonferroni adjusted p-values of one family of comparisons, in the order given: with
/// the m p-values sorted p_(1) <= ... <= p_(m), p~_(j) = max_{i <= j} min(1, (m - i + 1) p_(i)).
/// A comparison is significant at level alpha when its adjusted p-value is at most alpha; the
/// family's chance of any false claim is then at most alpha.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut adjusted = vec![0.0; m];
    let mut running = 0.0f64;
    for (i, &k) in order.iter().enumerate() {
        running = running.max(((m - i) as f64 * p[k]).min(1.0));
        adjusted[k] = running;
    }
    adjusted
}

/// The exact (Clopper-Pearson) two-sided 95% interval of a binomial proportion: `k` successes
/// in `n` trials (n >= 1). The lower end solves P(X >= k | p) = 0.025 (0 when k = 0), the
/// upper P(X <= k | p) = 0.025 (1 when k = n), by bisection on the binomial tail.
pub fn clopper_pearson(k: usize, n: usize) -> (f64, f64) {
    assert!(n >= 1 && k <= n, "{k} of {n}");
    // P(X <= k | p), summed in logs (n is a count of seeds: small).
    let cdf = |k: usize, p: f64| -> f64 {
        let ln_choose =
            |j: usize| -> f64 { (1..=j).map(|i| ((n - j + i) as f64 / i as f64).ln()).sum() };
        (0..=k)
            .map(|j| {
                let terms = ln_choose(j)
                    + if j > 0 { j as f64 * p.ln() } else { 0.0 }
                    + if n > j {
                        (n - j) as f64 * (1.0 - p).ln()
                    } else {
                        0.0
                    };
                terms.exp()
            })
            .sum::<f64>()
            .min(1.0)
    };
    let solve = |f: &dyn Fn(f64) -> f64| {
        // f increases in p from below 0.025 to above it.
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if f(mid) < 0.025 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let low = if k == 0 {
        0.0
    } else {
        // P(X >= k | p) = 1 - P(X <= k - 1 | p), increasing in p.
        solve(&|p| 1.0 - cdf(k - 1, p))
    };
    let high = if k == n {
        1.0
    } else {
        // P(X <= k | p) decreases in p: solve on 1 - p.
        1.0 - solve(&|q| cdf(k, 1.0 - q))
    };
    (low, high)
}

/// n choose k, if it fits.
fn binomial(n: usize, k: usize) -> Option<u128> {
    let k = k.min(n - k);
    let mut c: u128 = 1;
    for i in 0..k {
        c = c.checked_mul((n - i) as u128)? / (i + 1) as u128;
    }
    Some(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_permutation_test_by_hand() {
        // a = {3, 4}, b = {1, 2}: of the 6 splits only a's own has a difference of 2.
        assert_eq!(
            permutation_p_greater(&[3.0, 4.0], &[1.0, 2.0]),
            Some(1.0 / 6.0)
        );
        // The other direction: every split is at least -2.
        assert_eq!(permutation_p_greater(&[1.0, 2.0], &[3.0, 4.0]), Some(1.0));
        // Identical samples: every split ties.
        assert_eq!(permutation_p_greater(&[1.0; 3], &[1.0; 3]), Some(1.0));
        assert_eq!(permutation_p_greater(&[], &[1.0]), None);
        // Ten against ten, well separated: C(20,10) = 184756 splits, so sampled; the p-value
        // is near its floor 1/20001.
        let a: Vec<f64> = (0..10).map(|k| 10.0 + k as f64).collect();
        let b: Vec<f64> = (0..10).map(|k| k as f64 * 0.5).collect();
        let p = permutation_p_greater(&a, &b).unwrap();
        assert!(p < 0.001, "{p}");
        assert_eq!(permutation_p_greater(&a, &b), Some(p), "a fixed seed");
        let q = permutation_p_greater(&b, &a).unwrap();
        assert!(q > 0.99, "{q}");
    }

    #[test]
    fn holm_by_hand() {
        // Sorted 0.01, 0.02, 0.04 with m = 3: 0.03, max(0.03, 0.04), max(0.04, 0.04).
        let adjusted = holm(&[0.04, 0.01, 0.02]);
        let expected = [0.04, 0.03, 0.04];
        for (a, e) in adjusted.iter().zip(expected) {
            assert!((a - e).abs() < 1e-12, "{adjusted:?}");
        }
        assert_eq!(holm(&[0.5, 0.9]), vec![1.0, 1.0]);
        assert!(holm(&[]).is_empty());
    }

    #[test]
    fn clopper_pearson_against_known_intervals() {
        let close = |(lo, hi): (f64, f64), (l, h): (f64, f64)| {
            (lo - l).abs() < 1e-4 && (hi - h).abs() < 1e-4
        };
        // 0 of 10: [0, 1 - 0.025^(1/10)] = [0, 0.3085]; 10 of 10 the mirror image.
        assert!(close(clopper_pearson(0, 10), (0.0, 0.308_5)));
        assert!(close(clopper_pearson(10, 10), (0.691_5, 1.0)));
        // 5 of 10: [0.1871, 0.8129] (the standard table).
        assert!(close(clopper_pearson(5, 10), (0.187_1, 0.812_9)));
        // 0 of 20: 1 - 0.025^(1/20) = 0.1684.
        assert!(close(clopper_pearson(0, 20), (0.0, 0.168_4)));
    }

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

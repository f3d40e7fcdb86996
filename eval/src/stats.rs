//! Statistics for the evaluation report: the paired Wilcoxon signed-rank test (normal
//! approximation with the tie correction; zero differences dropped, Wilcoxon's convention)
//! and a seeded bootstrap confidence interval of a mean difference.
//!
//! Flights are paired by seed (the same wind, turbulence, parameter spread and sensor
//! noise for every policy), so the test compares policies on the per-seed differences.

use rand::{Rng, SeedableRng};
use statrs::distribution::{ContinuousCDF, Normal};

/// Result of a one-sided paired test of "a is smaller than b".
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Paired {
    /// Pairs used (non-zero differences).
    pub n: usize,
    /// Sum of the ranks of the positive differences a - b.
    pub w_plus: f64,
    /// Normal-approximation z of W+ (negative when a tends to be smaller).
    pub z: f64,
    /// One-sided p-value of H1 "a < b" (median of a - b below zero).
    pub p_less: f64,
    /// One-sided p-value of the opposite, H1 "a > b".
    pub p_greater: f64,
}

/// Wilcoxon signed-rank test on the paired samples `a`, `b` (same length).
pub fn wilcoxon(a: &[f64], b: &[f64]) -> Paired {
    let mut d: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(x, y)| x - y)
        .filter(|v| *v != 0.0 && v.is_finite())
        .collect();
    let n = d.len();
    if n == 0 {
        return Paired {
            n,
            w_plus: 0.0,
            z: 0.0,
            p_less: 1.0,
            p_greater: 1.0,
        };
    }
    d.sort_by(|x, y| x.abs().total_cmp(&y.abs()));
    // Average ranks over ties of |d|, and the tie correction sum (t^3 - t).
    let mut w_plus = 0.0;
    let mut ties = 0.0;
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && d[j].abs() == d[i].abs() {
            j += 1;
        }
        let rank = (i + 1 + j) as f64 / 2.0; // mean of ranks i+1 ..= j
        for v in &d[i..j] {
            if *v > 0.0 {
                w_plus += rank;
            }
        }
        let t = (j - i) as f64;
        ties += t * t * t - t;
        i = j;
    }
    let nf = n as f64;
    let mean = nf * (nf + 1.0) / 4.0;
    let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - ties / 48.0;
    let z = if var > 0.0 {
        (w_plus - mean) / var.sqrt()
    } else {
        0.0
    };
    let norm = Normal::standard();
    Paired {
        n,
        w_plus,
        z,
        p_less: norm.cdf(z),
        p_greater: 1.0 - norm.cdf(z),
    }
}

/// Mean of a - b and its percentile-bootstrap 95 % interval (`resamples` draws, seeded).
pub fn mean_difference_ci(a: &[f64], b: &[f64], resamples: usize, seed: u64) -> (f64, f64, f64) {
    let d: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(x, y)| x - y)
        .filter(|v| v.is_finite())
        .collect();
    if d.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let n = d.len();
    let mean = d.iter().sum::<f64>() / n as f64;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| (0..n).map(|_| d[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    let at = |q: f64| means[((resamples - 1) as f64 * q).round() as usize];
    (mean, at(0.025), at(0.975))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilcoxon_matches_a_worked_example() {
        // Differences 1..=10, one negative (-3): W+ = 55 - 3 = 52, n = 10,
        // mean 27.5, var 10 * 11 * 21 / 24 = 96.25, z = 24.5 / 9.811 = 2.497,
        // p(greater) = 1 - Phi(2.497) = 0.00626 (by hand, from a normal table).
        let a: Vec<f64> = (1..=10)
            .map(|k| if k == 3 { -3.0 } else { k as f64 })
            .collect();
        let b = vec![0.0; 10];
        let t = wilcoxon(&a, &b);
        assert_eq!((t.n, t.w_plus), (10, 52.0));
        assert!((t.z - 2.4973).abs() < 1e-3, "{t:?}");
        assert!((t.p_greater - 0.00626).abs() < 1e-4, "{t:?}");
        assert!((t.p_less + t.p_greater - 1.0).abs() < 1e-12);
        // No evidence either way when the samples are equal.
        assert_eq!(wilcoxon(&b, &b).n, 0);
    }

    #[test]
    fn bootstrap_interval_contains_the_mean_and_is_seeded() {
        let a: Vec<f64> = (0..50).map(|k| (k % 7) as f64).collect();
        let b = vec![1.0; 50];
        let (m, lo, hi) = mean_difference_ci(&a, &b, 2000, 1);
        assert!(lo < m && m < hi, "{lo} {m} {hi}");
        assert_eq!(mean_difference_ci(&a, &b, 2000, 1), (m, lo, hi));
    }
}

//! Small statistics over plain slices, shared by the simulator's summaries, the RL stage and
//! the results.

/// Index of the largest value (the first of equal ones; 0 for an empty slice).
pub fn argmax(values: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate() {
        if v > values[best] {
            best = i;
        }
    }
    best
}

/// Sample mean and standard error of the mean (0 for fewer than two values).
pub fn mean_and_sem(values: &[f64]) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (0.0, 0.0);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (mean, (var / n as f64).sqrt())
}

/// The two-sided confidence level of every interval the report gives.
pub const LEVEL: f64 = 0.90;

/// A mean (of values, or a difference of two means) with its standard error and two-sided
/// [`LEVEL`] interval from Student's t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// The values it was computed from (pairs, for a paired difference).
    pub n: usize,
    pub mean: f64,
    pub sem: f64,
    pub lo: f64,
    pub hi: f64,
}

/// The mean of `values` and its t interval with n − 1 degrees of freedom: for paired
/// differences, the paired t interval. None for fewer than two values or a non-finite one.
pub fn t_interval(values: &[f64]) -> Option<Interval> {
    let n = values.len();
    if n < 2 || values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let (mean, sem) = mean_and_sem(values);
    let half = t_quantile(n as f64 - 1.0) * sem;
    Some(Interval { n, mean, sem, lo: mean - half, hi: mean + half })
}

/// mean(a) − mean(b) of two independent samples, with Welch's interval (the
/// Welch–Satterthwaite degrees of freedom). `n` is the smaller sample's size.
pub fn welch_interval(a: &[f64], b: &[f64]) -> Option<Interval> {
    let (ia, ib) = (t_interval(a)?, t_interval(b)?);
    let (va, vb) = (ia.sem.powi(2), ib.sem.powi(2));
    let sem = (va + vb).sqrt();
    let mean = ia.mean - ib.mean;
    let df = if sem > 0.0 {
        (va + vb).powi(2) / (va.powi(2) / (a.len() - 1) as f64 + vb.powi(2) / (b.len() - 1) as f64)
    } else {
        (a.len() + b.len() - 2) as f64
    };
    let half = t_quantile(df) * sem;
    Some(Interval { n: a.len().min(b.len()), mean, sem, lo: mean - half, hi: mean + half })
}

/// The (1 + [`LEVEL`]) / 2 quantile of Student's t with `df` degrees of freedom.
fn t_quantile(df: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    StudentsT::new(0.0, 1.0, df).expect("df > 0").inverse_cdf(0.5 + LEVEL / 2.0)
}

/// A seed for the `stream`-th random stream of `index` within a run of seed `seed`
/// (SplitMix64 finalisation, so nearby inputs give unrelated seeds).
pub fn derive_seed(seed: u64, index: u64, stream: u64) -> u64 {
    let mut z = seed
        .wrapping_add(index.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(stream.wrapping_mul(0xD1B5_4A32_D192_ED03));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argmax_takes_the_first_of_equal_maxima() {
        assert_eq!(argmax(&[0.1, 0.7, 0.7, 0.2]), 1);
        assert_eq!(argmax(&[]), 0);
    }

    #[test]
    fn mean_and_sem_of_known_values() {
        // mean 2.5, sample variance 5/3, s.e. sqrt(5/3 / 4)
        let (mean, sem) = mean_and_sem(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(mean, 2.5);
        assert!((sem - (5.0f64 / 12.0).sqrt()).abs() < 1e-12);
        assert_eq!(mean_and_sem(&[3.0]), (3.0, 0.0));
    }

    #[test]
    fn the_paired_t_interval_of_a_small_table_matches_the_hand_computation() {
        // Differences 1, 2, 3, 4, 5: mean 3, sd sqrt(2.5), s.e. sqrt(0.5) = 0.70711;
        // t(0.95, 4) = 2.13185 (tables), so the 90 % interval is 3 ± 1.50745.
        let i = t_interval(&[1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
        assert_eq!((i.n, i.mean), (5, 3.0));
        assert!((i.sem - 0.5f64.sqrt()).abs() < 1e-12);
        assert!((i.lo - (3.0 - 1.50745)).abs() < 1e-4 && (i.hi - (3.0 + 1.50745)).abs() < 1e-4, "{i:?}");
        // Two values: t(0.95, 1) = 6.31375.
        let i = t_interval(&[0.0, 2.0]).unwrap();
        assert!((i.hi - (1.0 + 6.31375)).abs() < 1e-4, "{i:?}");
        assert_eq!(t_interval(&[1.0]), None);
        assert_eq!(t_interval(&[1.0, f64::NAN]), None);
    }

    #[test]
    fn welch_interval_of_two_small_samples_matches_the_hand_computation() {
        // a = 1, 2, 3 (mean 2, var 1), b = 0, 0, 3, 5 (mean 2, var 6): difference 0,
        // s.e.² = 1/3 + 6/4 = 1.83333, df = 1.83333² / ((1/3)²/2 + 1.5²/3) = 4.1724,
        // t(0.95, 4.1724) = 2.1068 (scipy.stats.t.ppf).
        let i = welch_interval(&[1.0, 2.0, 3.0], &[0.0, 0.0, 3.0, 5.0]).unwrap();
        assert_eq!(i.n, 3);
        assert!(i.mean.abs() < 1e-12);
        assert!((i.sem - 1.833333f64.sqrt()).abs() < 1e-6);
        let half = i.hi - i.mean;
        assert!((half / i.sem - 2.1068).abs() < 1e-3, "t = {}", half / i.sem);
    }
}

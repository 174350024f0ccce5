//! How a claim is judged: three-valued verdicts, and the tests on the 90 % interval of a
//! per-repetition paired difference that give them.

use std::fmt::Write as _;

use crate::stats::{Interval, LEVEL};

/// Fewer repetitions than this are not judged by an interval: at n = 4 the t quantile of a
/// 90 % interval is 2.35 (6.31 at n = 2), so intervals of a few repetitions are too wide to
/// tell methods apart and a verdict would say more of the scale than of the methods.
pub const MIN_REPETITIONS: usize = 5;

/// The margin of "close to", "on par" and "as good as": this share of the reference method's
/// mean reward (the method the claim compares with).
pub const MARGIN: f64 = 0.10;

/// A claim's verdict.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    Holds,
    /// The point estimate passes the rule, its interval (or a part of the claim) does not.
    Partly,
    No,
    /// The run cannot tell, and why (too few repetitions, a method it did not run).
    NotJudged(String),
}

impl Verdict {
    fn badness(&self) -> u8 {
        match self {
            Verdict::Holds => 0,
            Verdict::Partly => 1,
            Verdict::NotJudged(_) => 2,
            Verdict::No => 3,
        }
    }

    /// The worse of two verdicts (a claim of several parts holds as its worst part).
    pub fn worst(self, other: Verdict) -> Verdict {
        if other.badness() > self.badness() {
            other
        } else {
            self
        }
    }

    /// The verdict of a rule applied to each of several encoders: holds where every one passes,
    /// partly where the mean passes but not every one, no otherwise.
    pub fn of_parts(every: bool, mean: bool) -> Verdict {
        match (every, mean) {
            (true, _) => Verdict::Holds,
            (false, true) => Verdict::Partly,
            (false, false) => Verdict::No,
        }
    }

    /// The report's cell.
    pub fn cell(&self) -> String {
        match self {
            Verdict::Holds => "holds".into(),
            Verdict::Partly => "**partly**".into(),
            Verdict::No => "**no**".into(),
            Verdict::NotJudged(why) => format!("not judged ({why})"),
        }
    }
}

/// A test of a difference (first method − second) on its 90 % interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Test {
    /// The first above the second: the interval above 0.
    Above,
    /// The first not worse than the second by more than the margin (non-inferiority): the
    /// interval above −margin.
    NotBelow(f64),
    /// On par (equivalence, two one-sided tests at 5 % each): the interval inside ±margin.
    OnPar(f64),
}

impl Test {
    /// The verdict on `interval`: holds where the interval passes, partly where only the
    /// point estimate does, no where neither does.
    pub fn judge(self, i: &Interval) -> Verdict {
        let (interval, point) = match self {
            Test::Above => (i.lo > 0.0, i.mean > 0.0),
            Test::NotBelow(m) => (i.lo > -m, i.mean > -m),
            Test::OnPar(m) => (i.lo > -m && i.hi < m, i.mean.abs() < m),
        };
        Verdict::of_parts(interval, point)
    }

    /// How far the interval is inside the rule (negative: outside): the worst of several
    /// comparisons is the one with the least slack.
    pub fn slack(self, i: &Interval) -> f64 {
        match self {
            Test::Above => i.lo,
            Test::NotBelow(m) => i.lo + m,
            Test::OnPar(m) => m - i.lo.abs().max(i.hi.abs()),
        }
    }

    /// The rule in words, for the report's test column.
    pub fn describe(self) -> String {
        let level = format!("{:.0} %", LEVEL * 100.0);
        match self {
            Test::Above => format!("paired difference, {level} interval above 0"),
            Test::NotBelow(_) => {
                format!("paired difference, {level} interval above −{:.0} % of the reference", MARGIN * 100.0)
            }
            Test::OnPar(_) => format!(
                "equivalence: paired difference, {level} interval inside ±{:.0} % of the reference",
                MARGIN * 100.0
            ),
        }
    }
}

/// One comparison of two methods over the repetitions they share.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// What is compared, e.g. "mtlrp − lrp-4 at d = 8000".
    pub label: String,
    pub test: Test,
    /// The per-repetition differences.
    pub differences: Vec<f64>,
    pub interval: Option<Interval>,
}

impl Comparison {
    pub fn new(label: String, test: Test, differences: Vec<f64>) -> Self {
        let interval = crate::stats::t_interval(&differences);
        Comparison { label, test, differences, interval }
    }

    /// The comparison of two independent samples (Welch's interval): `n` is the smaller one.
    pub fn unpaired(label: String, test: Test, a: &[f64], b: &[f64]) -> Self {
        let interval = crate::stats::welch_interval(a, b);
        Comparison { label, test, differences: Vec::new(), interval }
    }

    fn n(&self) -> usize {
        self.interval.map_or(self.differences.len(), |i| i.n)
    }

    pub fn verdict(&self) -> Verdict {
        match self.interval {
            _ if self.n() == 0 => Verdict::NotJudged(format!("no rows for {}", self.label)),
            Some(i) if i.n >= MIN_REPETITIONS => self.test.judge(&i),
            _ => Verdict::NotJudged(format!(
                "at this scale: {} repetitions; a {:.0} % interval needs at least {MIN_REPETITIONS}",
                self.n(),
                LEVEL * 100.0
            )),
        }
    }

    /// "mtlrp − lrp-4 at d = 8000: 0.59 ± 0.09, 90 % [0.42, 0.76], higher in 10 of 10".
    pub fn describe(&self) -> String {
        let mut s = self.label.clone();
        match self.interval {
            Some(i) => {
                write!(s, ": {:.2} ± {:.2}, {:.0} % [{:.2}, {:.2}]", i.mean, i.sem, LEVEL * 100.0, i.lo, i.hi)
                    .expect("String");
            }
            None if !self.differences.is_empty() => {
                let mean = self.differences.iter().sum::<f64>() / self.differences.len() as f64;
                write!(s, ": {mean:.2}").expect("String");
            }
            None => s.push_str(": no rows"),
        }
        if !self.differences.is_empty() {
            let higher = self.differences.iter().filter(|&&d| d > 0.0).count();
            write!(s, ", higher in {higher} of {}", self.differences.len()).expect("String");
        }
        s
    }

    /// The slack of [`Test::slack`] (−∞ without an interval: such a comparison is the worst).
    pub fn slack(&self) -> f64 {
        self.interval.map_or(f64::NEG_INFINITY, |i| self.test.slack(&i))
    }
}

/// The verdict of several comparisons (their worst), and the one that gave it: the worst
/// verdict, of those the one with the least slack.
pub fn worst_of(comparisons: &[Comparison]) -> Option<(Verdict, &Comparison)> {
    let worst = comparisons.iter().max_by(|a, b| {
        let (va, vb) = (a.verdict().badness(), b.verdict().badness());
        va.cmp(&vb).then(b.slack().total_cmp(&a.slack()))
    })?;
    let verdict = comparisons.iter().map(Comparison::verdict).fold(Verdict::Holds, Verdict::worst);
    Some((verdict, worst))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn interval(mean: f64, half: f64) -> Interval {
        Interval { n: 10, mean, sem: half / 2.0, lo: mean - half, hi: mean + half }
    }

    #[test]
    fn each_test_holds_on_its_interval_and_partly_on_its_point_estimate() {
        // The dynamic cue's MT-LRP − LRP-4 of the full run: 0.59, 90 % [0.42, 0.76], margin 0.71.
        let on_par = Test::OnPar(0.71);
        assert_eq!(on_par.judge(&interval(0.59, 0.17)), Verdict::Partly);
        assert_eq!(on_par.judge(&interval(-0.07, 0.18)), Verdict::Holds);
        assert_eq!(on_par.judge(&interval(0.8, 0.1)), Verdict::No);
        assert_eq!(Test::Above.judge(&interval(1.0, 0.5)), Verdict::Holds);
        assert_eq!(Test::Above.judge(&interval(0.3, 0.5)), Verdict::Partly);
        assert_eq!(Test::Above.judge(&interval(-0.1, 0.05)), Verdict::No);
        assert_eq!(Test::NotBelow(0.7).judge(&interval(-0.1, 0.5)), Verdict::Holds);
        assert_eq!(Test::NotBelow(0.7).judge(&interval(-0.5, 0.5)), Verdict::Partly);
        assert_eq!(Test::NotBelow(0.7).judge(&interval(-0.8, 0.05)), Verdict::No);
    }

    #[test]
    fn a_paired_comparison_of_a_small_table_is_judged_and_described_by_hand() {
        // Differences 1..5: mean 3, s.e. 0.71, t(0.95, 4) = 2.132: 90 % [1.49, 4.51].
        let c = Comparison::new("a − b at d = 10".into(), Test::Above, vec![1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(c.verdict(), Verdict::Holds);
        assert_eq!(c.describe(), "a − b at d = 10: 3.00 ± 0.71, 90 % [1.49, 4.51], higher in 5 of 5");
        // Equivalence within ±1.5 of the same differences: the point estimate is outside.
        let c = Comparison::new("a − b".into(), Test::OnPar(1.5), vec![1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(c.verdict(), Verdict::No);
        // Differences −1, 0, 1, 2, 3: mean 1, 90 % [−0.51, 2.51]; equivalent within ±3, not ±2.
        let d = vec![-1.0, 0.0, 1.0, 2.0, 3.0];
        assert_eq!(Comparison::new("x".into(), Test::OnPar(3.0), d.clone()).verdict(), Verdict::Holds);
        assert_eq!(Comparison::new("x".into(), Test::OnPar(2.0), d.clone()).verdict(), Verdict::Partly);
        assert_eq!(Comparison::new("x".into(), Test::Above, d).verdict(), Verdict::Partly);
    }

    #[test]
    fn few_repetitions_are_not_judged_and_the_worst_part_decides() {
        let few = Comparison::new("a − b".into(), Test::Above, vec![5.0, 6.0]);
        assert_eq!(
            few.verdict(),
            Verdict::NotJudged("at this scale: 2 repetitions; a 90 % interval needs at least 5".into())
        );
        assert!(few.describe().ends_with("5.50 ± 0.50, 90 % [2.34, 8.66], higher in 2 of 2"), "{}", few.describe());
        let none = Comparison::new("a − b".into(), Test::Above, Vec::new());
        assert_eq!(none.verdict(), Verdict::NotJudged("no rows for a − b".into()));
        let good = Comparison::new("good".into(), Test::Above, vec![1.0, 2.0, 3.0, 4.0, 5.0]);
        let bad = Comparison::new("bad".into(), Test::Above, vec![-1.0, -2.0, -3.0, -4.0, -5.0]);
        let both = [good.clone(), bad];
        let (verdict, which) = worst_of(&both).unwrap();
        assert_eq!((verdict, which.label.as_str()), (Verdict::No, "bad"));
        let (verdict, _) = worst_of(&[good, few]).unwrap();
        assert!(matches!(verdict, Verdict::NotJudged(_)));
        assert_eq!(Verdict::Holds.worst(Verdict::Partly).worst(Verdict::Holds), Verdict::Partly);
    }
}

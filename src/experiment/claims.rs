//! Every claim the paper's §5 makes, each judged by a stated rule on the
//! per-repetition rows of the run (see [`super::verdict`] for the tests and verdicts). Methods
//! share each repetition's data and seeds, so two methods are compared on their paired
//! differences; the three-car gap, across figures, on Welch's interval.

use super::figure_rows::{Evaluation, FigureRows};
use super::job::StageRow;
use super::results::nan_min;
use super::verdict::{worst_of, Comparison, Test, Verdict, MARGIN};
use super::Outcome;
use crate::config::Config;

pub const STATIC: &str = "fig3-static";
pub const DYNAMIC: &str = "fig3-dynamic";
pub const THREE_CARS: &str = "fig5-three-cars";
pub const FIG7: &str = "fig7-task-coherence";
/// The figures whose final MT-LRP encoders the gate and tracking claims judge.
pub const TRACKING: [&str; 3] = [STATIC, DYNAMIC, THREE_CARS];
/// "For d < 2 500" (the paper, on Fig. 3).
const SMALL_DATA: usize = 2500;
/// A state tracks a task's car where the car's position is fitted from it with this R².
pub const TRACKS: f64 = 0.8;

/// The paper's "all data": 40 episodes per task (8 000 samples with two cars).
pub const PAPER_EPISODES: usize = 40;

/// One row of the claims table.
pub struct Claim {
    pub claim: String,
    pub measured: String,
    /// The test or rule, in words.
    pub test: String,
    pub verdict: Verdict,
    /// The figures it is judged on: a claim on a figure with unfinished jobs is not final.
    pub needs: Vec<&'static str>,
    /// Whether the paper makes it of all data (its 40 episodes per task), so that a run with
    /// less cannot judge it.
    pub of_all_data: bool,
}

/// The run's figures by name.
struct Run<'a> {
    outcomes: &'a [(&'a str, Config, Outcome)],
}

impl<'a> Run<'a> {
    /// The rows of figure `name`: none where the run has no such figure or no finished stage
    /// of it (a `--partial` merge), whose claims are then left out.
    fn figure(&self, name: &'a str) -> Option<FigureRows<'a>> {
        let (n, _, o) = self.outcomes.iter().find(|(n, _, _)| *n == name)?;
        (!o.rows.is_empty()).then(|| FigureRows::new(n, &o.rows))
    }

    fn config(&self, name: &str) -> Option<&'a Config> {
        self.outcomes.iter().find(|(n, _, _)| *n == name).map(|(_, c, _)| c)
    }
}

fn reward(r: &StageRow) -> Option<f64> {
    Some(r.reward)
}

/// The representation-learning baselines of a figure: LRP, PCA and raw pixels.
fn baselines<'a>(f: &FigureRows<'a>) -> Vec<&'a str> {
    f.methods().into_iter().filter(|m| m.starts_with("lrp-") || m.starts_with("pca-") || *m == "raw").collect()
}

/// `a − b` at stage `d` under `evaluation`; `test` is given the margin, a share of `b`'s mean.
fn compare(
    f: &FigureRows,
    (a, b): (&str, &str),
    d: usize,
    evaluation: Evaluation,
    test: impl Fn(f64) -> Test,
) -> Comparison {
    let value = |r: &StageRow| evaluation.reward(r);
    let margin = MARGIN * f.mean(b, d, value).unwrap_or(0.0).abs();
    let label = format!("{}: {a} − {b} at d = {d}", f.name);
    Comparison::new(label, test(margin), f.paired((a, d), (b, d), value))
}

/// The verdict of `comparisons` and what was measured: each of up to four, or the counts and
/// the worst one.
fn judged(comparisons: &[Comparison]) -> (Verdict, String) {
    let Some((verdict, worst)) = worst_of(comparisons) else {
        return (Verdict::NotJudged("nothing to compare".into()), "no rows".into());
    };
    if comparisons.len() <= 4 {
        let all: Vec<String> = comparisons.iter().map(Comparison::describe).collect();
        return (verdict, all.join("; "));
    }
    let count = |v: &dyn Fn(&Verdict) -> bool| comparisons.iter().filter(|c| v(&c.verdict())).count();
    let measured = format!(
        "of {} comparisons {} hold, {} partly, {} no, {} not judged; the worst: {}",
        comparisons.len(),
        count(&|v| *v == Verdict::Holds),
        count(&|v| *v == Verdict::Partly),
        count(&|v| *v == Verdict::No),
        count(&|v| matches!(v, Verdict::NotJudged(_))),
        worst.describe()
    );
    (verdict, measured)
}

fn claim(
    claim: impl Into<String>,
    (verdict, measured): (Verdict, String),
    test: String,
    needs: &[&'static str],
) -> Claim {
    Claim { claim: claim.into(), measured, test, verdict, needs: needs.to_vec(), of_all_data: true }
}

impl Claim {
    /// The claim, made of every stage from where the curves have risen rather than of all data.
    fn over_stages(self) -> Claim {
        Claim { of_all_data: false, ..self }
    }
}

/// Why a claim of all data is not judged on `run`: a figure it needs has fewer episodes per
/// task than the paper (the quick scale).
fn short_of_all_data(run: &Run, needs: &[&str]) -> Option<String> {
    let short: Vec<String> = needs
        .iter()
        .filter_map(|&name| {
            let (episodes, f) = (run.config(name)?.experiment.episodes_per_task, run.figure(name)?);
            let d = f.last_stage();
            (episodes < PAPER_EPISODES && d > 0)
                .then(|| format!("{name} ends at d = {d}, the paper's all data is {}", d / episodes * PAPER_EPISODES))
        })
        .collect();
    (!short.is_empty()).then(|| format!("at this scale: {}", short.join("; ")))
}

/// Every claim of the paper that the run's figures can judge, in the paper's order.
pub fn claims(outcomes: &[(&str, Config, Outcome)]) -> Vec<Claim> {
    let run = Run { outcomes };
    let mut claims = Vec::new();
    claims.extend(upper_baseline(&run));
    if let Some(f) = run.figure(STATIC) {
        claims.push(static_above(&f));
        claims.push(static_close(&f));
        claims.extend(static_lrp_short(&f));
    }
    claims.extend(three_car_gap(&run));
    if let Some(f) = run.figure(DYNAMIC) {
        claims.extend(dynamic_on_par(&f));
    }
    claims.extend(as_good_everywhere(&run));
    claims.extend(one_gate_per_task(&run));
    claims.extend(tracking(&run));
    if let Some(f) = run.figure(FIG7) {
        claims.extend(task_coherence(&f, run.config(FIG7).expect("a figure has a config")));
    }
    for c in claims.iter_mut().filter(|c| c.of_all_data) {
        if let Some(why) = short_of_all_data(&run, &c.needs) {
            c.verdict = Verdict::NotJudged(why);
        }
    }
    claims
}

/// "No method reaches the performance of the upper baseline" (Fig. 3, both cues).
fn upper_baseline(run: &Run) -> Option<Claim> {
    let figures: Vec<FigureRows> = [STATIC, DYNAMIC].into_iter().filter_map(|n| run.figure(n)).collect();
    let comparisons: Vec<Comparison> = figures
        .iter()
        .flat_map(|f| {
            let d = f.last_stage();
            let learned = std::iter::once("mtlrp").chain(baselines(f));
            learned
                .map(move |m| compare(f, ("true-position", m), d, Evaluation::Paper, |_| Test::Above))
                .collect::<Vec<_>>()
        })
        .collect();
    (!figures.is_empty()).then(|| {
        claim(
            "Fig. 3: no method reaches the upper baseline (true position), with all data",
            judged(&comparisons),
            Test::Above.describe(),
            &[STATIC, DYNAMIC],
        )
    })
}

/// "MT-LRP extracts better state representations": above every baseline with all data.
fn static_above(f: &FigureRows) -> Claim {
    let d = f.last_stage();
    let comparisons: Vec<Comparison> =
        baselines(f).into_iter().map(|b| compare(f, ("mtlrp", b), d, Evaluation::Paper, |_| Test::Above)).collect();
    claim(
        format!("static cue: MT-LRP above LRP, PCA and raw pixels with all data (d = {d}; the paper: 8 000)"),
        judged(&comparisons),
        Test::Above.describe(),
        &[STATIC],
    )
}

/// The stages "for d < 2 500" that the curves have risen by (see [`FigureRows::risen_stage`]).
fn small_data_stages(f: &FigureRows) -> Vec<usize> {
    let from = f.risen_stage();
    f.stages("mtlrp").into_iter().filter(|&d| d >= from && d < SMALL_DATA).collect()
}

fn window_words(stages: &[usize]) -> String {
    match stages {
        [] => "no stage".into(),
        [d] => format!("d = {d}"),
        [first, .., last] => format!("{} stages, d = {first}–{last}", stages.len()),
    }
}

/// "MT-LRP gets very close to the performance of the upper baseline, especially for very low
/// amounts of training data (d < 2500)": not below the true position by more than the margin
/// at any stage from where the curves have risen up to 2 500.
fn static_close(f: &FigureRows) -> Claim {
    let stages = small_data_stages(f);
    let comparisons: Vec<Comparison> =
        stages.iter().map(|&d| compare(f, ("mtlrp", "true-position"), d, Evaluation::Paper, Test::NotBelow)).collect();
    let (verdict, measured) = if comparisons.is_empty() {
        (Verdict::NotJudged(format!("no stage between d = {} and {SMALL_DATA}", f.risen_stage())), "—".into())
    } else {
        let (v, worst) = worst_of(&comparisons).expect("comparisons");
        (v, format!("worst of {}: {}", window_words(&stages), worst.describe()))
    };
    claim(
        format!(
            "static cue: MT-LRP close to the true position for d < 2 500 (every stage from d = {}, where the true position has reached half its final reward)",
            f.risen_stage()
        ),
        (verdict, measured),
        Test::NotBelow(0.0).describe(),
        &[STATIC],
    )
    .over_stages()
}

/// "MT-LRP gets very close to the performance of the upper baseline, especially for very low
/// amounts of training data (d < 2500), whereas LRP does not even attain this level of
/// performance for the full training set d = 8000": per repetition, MT-LRP at the last stage
/// below 2 500 minus LRP at all data.
fn static_lrp_short(f: &FigureRows) -> Vec<Claim> {
    let (small, full) = (small_data_stages(f).last().copied(), f.last_stage());
    let lrps: Vec<&str> = baselines(f).into_iter().filter(|m| m.starts_with("lrp-")).collect();
    if lrps.is_empty() {
        return vec![no_lrp(
            "static cue: LRP does not reach, even with all data, MT-LRP's level for d < 2 500",
            STATIC,
        )];
    }
    lrps.into_iter()
        .map(|lrp| {
            let text = format!("static cue: {lrp} does not reach, even at d = {full}, MT-LRP's level for d < 2 500");
            let Some(small) = small else {
                let why = format!("no stage between d = {} and {SMALL_DATA}", f.risen_stage());
                return claim(text, (Verdict::NotJudged(why), "—".into()), Test::Above.describe(), &[STATIC]);
            };
            let c = Comparison::new(
                format!("{}: mtlrp at d = {small} − {lrp} at d = {full}", f.name),
                Test::Above,
                f.paired(("mtlrp", small), (lrp, full), reward),
            );
            claim(text, (c.verdict(), c.describe()), Test::Above.describe(), &[STATIC])
        })
        .collect()
}

/// "The gap between MT-LRP and LRP increases even more if we add another car": the gap per
/// repetition with three cars minus that with two, on Welch's interval (different data).
fn three_car_gap(run: &Run) -> Option<Claim> {
    let (two, three) = (run.figure(STATIC)?, run.figure(THREE_CARS)?);
    let gap = |f: &FigureRows| {
        let d = f.last_stage();
        f.paired(("mtlrp", d), ("lrp-4", d), reward)
    };
    let (g3, g2) = (gap(&three), gap(&two));
    let label =
        format!("gap (mtlrp − lrp-4 at all data) with three cars {} − with two {}", mean_words(&g3), mean_words(&g2));
    let c = Comparison::unpaired(label, Test::Above, &g3, &g2);
    Some(claim(
        "three cars: the MT-LRP − LRP-4 gap larger than with two cars",
        (c.verdict(), c.describe()),
        "Welch's 90 % interval of the difference of the gaps above 0 (the figures' data differ)".into(),
        &[STATIC, THREE_CARS],
    ))
}

/// A claim about LRP on a figure that ran no LRP.
fn no_lrp(text: &str, figure: &'static str) -> Claim {
    let verdict = Verdict::NotJudged(format!("{figure} ran no lrp-M"));
    claim(text, (verdict, "—".into()), Test::Above.describe(), &[figure])
}

fn mean_words(v: &[f64]) -> String {
    if v.is_empty() {
        "—".into()
    } else {
        format!("{:.2}", v.iter().sum::<f64>() / v.len() as f64)
    }
}

/// "In the dynamic-visual-cue scenario LRP-4 performs on par with MT-LRP. Surprisingly,
/// running LRP with only two dimensions suffices": equivalence with all data.
fn dynamic_on_par(f: &FigureRows) -> Vec<Claim> {
    let d = f.last_stage();
    let lrps: Vec<&str> = baselines(f).into_iter().filter(|m| m.starts_with("lrp-")).collect();
    if lrps.is_empty() {
        return vec![no_lrp("dynamic cue: LRP on par with MT-LRP with all data", DYNAMIC)];
    }
    lrps.into_iter()
        .map(|lrp| {
            let c = compare(f, (lrp, "mtlrp"), d, Evaluation::Paper, Test::OnPar);
            claim(
                format!("dynamic cue: {lrp} on par with MT-LRP with all data"),
                (c.verdict(), c.describe()),
                Test::OnPar(0.0).describe(),
                &[DYNAMIC],
            )
        })
        .collect()
}

/// "MT-LRP allows to learn as good or better policies than the baselines in all slot-car
/// scenarios": not below any baseline by more than the margin, at any stage from where the
/// curves have risen.
fn as_good_everywhere(run: &Run) -> Option<Claim> {
    let figures: Vec<FigureRows> = TRACKING.into_iter().filter_map(|n| run.figure(n)).collect();
    let mut comparisons = Vec::new();
    for f in &figures {
        let from = f.risen_stage();
        for b in baselines(f) {
            for d in f.stages("mtlrp").into_iter().filter(|&d| d >= from) {
                comparisons.push(compare(f, ("mtlrp", b), d, Evaluation::Paper, Test::NotBelow));
            }
        }
    }
    (!figures.is_empty()).then(|| {
        claim(
            "all scenarios: MT-LRP as good as or better than every baseline (every stage from where the true position has reached half its final reward)",
            judged(&comparisons),
            Test::NotBelow(0.0).describe(),
            &TRACKING,
        )
        .over_stages()
    })
}

/// Fig. 4: "the task is detected with high accuracy … its entropy evaluated on the data is
/// close to zero", judged on every final MT-LRP encoder of the two- and three-car figures.
fn one_gate_per_task(run: &Run) -> Option<Claim> {
    let (mut every, mut mean, mut parts) = (true, true, Vec::new());
    for f in TRACKING.into_iter().filter_map(|n| run.figure(n)) {
        let mut rows = f.at("mtlrp", f.last_stage());
        rows.retain(|_, r| r.purity.is_some());
        if rows.is_empty() {
            continue;
        }
        let tasks = rows.values().map(|r| r.reward_per_task.len()).max().unwrap_or(0);
        let passes = |r: &StageRow| {
            r.purity.is_some_and(|p| p >= 0.95) && r.entropy.is_some_and(|e| e <= 0.1) && r.gates_used == Some(tasks)
        };
        let n = rows.len() as f64;
        let avg = |v: &dyn Fn(&StageRow) -> f64| rows.values().map(|r| v(r)).sum::<f64>() / n;
        let (purity, entropy) = (avg(&|r| r.purity.unwrap_or(0.0)), avg(&|r| r.entropy.unwrap_or(f64::NAN)));
        let gates = avg(&|r| r.gates_used.unwrap_or(0) as f64);
        let ok = rows.values().filter(|r| passes(r)).count();
        every &= ok == rows.len();
        mean &= purity >= 0.95 && entropy <= 0.1 && (gates - tasks as f64).abs() < 1e-9;
        let worst_purity = rows.values().filter_map(|r| r.purity).fold(f64::INFINITY, f64::min);
        let worst_entropy = rows.values().filter_map(|r| r.entropy).fold(0.0, f64::max);
        parts.push(format!(
            "{}: {ok} of {} (worst purity {worst_purity:.3}, highest entropy {worst_entropy:.4} nats, gates used {gates:.1} for {tasks} tasks)",
            f.name,
            rows.len()
        ));
    }
    (!parts.is_empty()).then(|| {
        claim(
            "Fig. 4: one gate per task, χ's entropy near zero (two cars: 2 gates, three cars: 3)",
            (Verdict::of_parts(every, mean), parts.join("; ")),
            "every final MT-LRP encoder: purity ≥ 0.95, entropy ≤ 0.1 nats, as many gates used as tasks (partly: the means pass)".into(),
            &TRACKING,
        )
    })
}

/// Fig. 4: "the states reflect the circular structure of the track … MT-LRP has learned …
/// to represent the position of each car", judged per encoder and per task.
fn tracking(run: &Run) -> Option<Claim> {
    let (mut tracking, mut encoders, mut parts) = (0, 0, Vec::new());
    for f in TRACKING.into_iter().filter_map(|n| run.figure(n)) {
        let r2 = f.values("mtlrp", f.last_stage(), |r| r.min_position_r2);
        if r2.is_empty() {
            continue;
        }
        let k = r2.values().filter(|&&r| r >= TRACKS).count();
        let worst = r2.values().copied().fold(f64::INFINITY, nan_min);
        tracking += k;
        encoders += r2.len();
        parts.push(format!("{} {k} of {}, worst {worst:.3}", f.name, r2.len()));
    }
    (encoders > 0).then(|| {
        let measured = format!(
            "{tracking} of {encoders} final MT-LRP encoders have every task's position R² ≥ {TRACKS} ({}); every stage: the tracking table below",
            parts.join("; ")
        );
        claim(
            "Fig. 4: the states trace the circuit, for every task",
            (Verdict::of_parts(tracking == encoders, 2 * tracking > encoders), measured),
            format!("every final encoder, every task: R² ≥ {TRACKS} (partly: most do)"),
            &TRACKING,
        )
    })
}

/// Fig. 7's claims, on the paper's evaluation and on the low-noise one.
fn task_coherence(f: &FigureRows, cfg: &Config) -> Vec<Claim> {
    let d = f.last_stage();
    let low_noise = cfg.rl.final_test_episodes_per_task;
    let mut claims = Vec::new();
    for (evaluation, words) in [
        (Evaluation::Paper, format!("{} test episode per task, the paper's", cfg.rl.test_episodes_per_task)),
        (Evaluation::LowNoise, format!("{low_noise} test episodes per task")),
    ] {
        let poorer = |m: &str| compare(f, ("mtlrp", m), d, evaluation, |_| Test::Above);
        let none = poorer("mtlrp-none");
        let entropy = f.values("mtlrp-none", d, |r| r.entropy);
        let high = entropy.values().filter(|&&e| e > 0.5).count();
        let mean_entropy = entropy.values().sum::<f64>() / entropy.len().max(1) as f64;
        let entropy_ok = if mean_entropy > 0.5 { Verdict::Holds } else { Verdict::No };
        claims.push(claim(
            format!("Fig. 7 ({words}): without task coherence poor, χ high-entropy"),
            (
                none.verdict().worst(entropy_ok),
                format!(
                    "{}; entropy {mean_entropy:.3} nats (above 0.5 in {high} of {})",
                    none.describe(),
                    entropy.len()
                ),
            ),
            format!("{}; mean entropy > 0.5 nats", Test::Above.describe()),
            &[FIG7],
        ));
        let sep = poorer("mtlrp-separation");
        let gates = f.values("mtlrp-separation", d, |r| r.gates_used.map(|g| g as f64));
        let all_gates = gates.values().filter(|&&g| g as usize == cfg.model.gates).count();
        let mean_gates = gates.values().sum::<f64>() / gates.len().max(1) as f64;
        let tasks = f.at("mtlrp-separation", d).values().map(|r| r.reward_per_task.len()).max().unwrap_or(0);
        let gates_ok = Verdict::of_parts(!gates.is_empty() && all_gates == gates.len(), mean_gates > tasks as f64);
        claims.push(claim(
            format!("Fig. 7 ({words}): separation only poor, as many gates used as there are ({})", cfg.model.gates),
            (
                sep.verdict().worst(gates_ok),
                format!(
                    "{}; all {} gates used in {all_gates} of {} (mean {mean_gates:.1})",
                    sep.describe(),
                    cfg.model.gates,
                    gates.len()
                ),
            ),
            format!(
                "{}; every encoder uses every gate (partly: more gates than tasks on average)",
                Test::Above.describe()
            ),
            &[FIG7],
        ));
        let con = compare(f, ("mtlrp-consistency", "mtlrp"), d, evaluation, Test::OnPar);
        claims.push(claim(
            format!("Fig. 7 ({words}): consistency only about as good as both"),
            (con.verdict(), con.describe()),
            Test::OnPar(0.0).describe(),
            &[FIG7],
        ));
    }
    let states = Comparison::new(
        format!("{}: min position R² of mtlrp − mtlrp-separation at d = {d}", f.name),
        Test::Above,
        f.paired(("mtlrp", d), ("mtlrp-separation", d), |r| r.min_position_r2),
    );
    let purity = f.mean("mtlrp-separation", d, |r| r.purity);
    claims.push(claim(
        "Fig. 7: separation only gives bad state representations",
        (
            states.verdict(),
            format!(
                "{}; separation's gate purity {}",
                states.describe(),
                purity.map_or("—".into(), |p| format!("{p:.2}"))
            ),
        ),
        format!("{} (the smallest per-task position R²)", Test::Above.describe()),
        &[FIG7],
    ));
    claims
}

/// The calibration line: the random agent's reward pooled over every stage and repetition of
/// each figure. Not a claim: the track was calibrated to give about the paper's −84.9.
pub fn calibration(outcomes: &[(&str, Config, Outcome)]) -> Option<String> {
    let parts: Vec<String> = outcomes
        .iter()
        .filter_map(|(name, _, o)| {
            let rewards: Vec<f64> = o.rows.iter().filter(|r| r.method == "random").map(|r| r.reward).collect();
            let (mean, sem) = crate::stats::mean_and_sem(&rewards);
            (!rewards.is_empty()).then(|| format!("{mean:.1} ± {sem:.1} ({name}, {} stage-runs)", rewards.len()))
        })
        .collect();
    (!parts.is_empty()).then(|| {
        format!(
            "Calibration, not a claim: the random agent earns {} per episode, pooled over every stage and repetition; the paper: −84.9 ± 0.72. The track was calibrated to this level (the deviations table), so it checks the simulator, not a method.",
            parts.join(", ")
        )
    })
}

/// Per figure and encoder method: the stage-encoders that do not track every task (R² < 0.8)
/// and their rate, below 2 500 samples (from where the curves have risen) and above (before
/// the last stage); the last stage's count, and the chance that every final encoder tracks at
/// the rate above 2 500.
pub fn tracking_table(outcomes: &[(&str, Config, Outcome)]) -> String {
    let mut md = String::from(
        "| figure | method | stages | stage-encoders | not tracking every task | rate | final stage: tracking | chance all final track at that rate |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for (name, _, o) in outcomes.iter().filter(|(n, _, _)| TRACKING.contains(n)) {
        let f = FigureRows::new(name, &o.rows);
        let (from, last) = (f.risen_stage(), f.last_stage());
        for m in f.methods().into_iter().filter(|m| *m == "mtlrp" || m.starts_with("lrp-")) {
            let finals = f.values(m, last, |r| r.min_position_r2);
            if finals.is_empty() {
                continue;
            }
            let tracking = finals.values().filter(|&&r| r >= TRACKS).count();
            for (lo, hi, is_large) in [(from, SMALL_DATA.min(last), false), (SMALL_DATA, last, true)] {
                let stages: Vec<usize> = f.stages(m).into_iter().filter(|&d| d >= lo && d < hi).collect();
                let r2: Vec<f64> =
                    stages.iter().flat_map(|&d| f.values(m, d, |r| r.min_position_r2).into_values()).collect();
                // NaN (a task too small to fit) counts as not tracking.
                let failing = r2.iter().filter(|&&r| r.is_nan() || r < TRACKS).count();
                let rate = failing as f64 / r2.len().max(1) as f64;
                let final_cell = if is_large { format!("{tracking} of {}", finals.len()) } else { "—".into() };
                let chance = if is_large && !r2.is_empty() {
                    format!("{:.2}", (1.0 - rate).powi(finals.len() as i32))
                } else {
                    "—".into()
                };
                let rate_cell = if r2.is_empty() { "—".into() } else { format!("{:.1} %", 100.0 * rate) };
                md.push_str(&super::report::row(&[
                    name,
                    m,
                    &window_words(&stages),
                    &r2.len().to_string(),
                    &failing.to_string(),
                    &rate_cell,
                    &final_cell,
                    &chance,
                ]));
            }
        }
    }
    md
}

//! `cargo run --release -p mtlrp-model --example pair_forms [--features flex] -- [R] [groups=G]
//! [actions=A] [flex]`: the training step of a population (R members, default 8, in G groups,
//! default one per member) with its same-action pairs listed and with them as masks, timed in
//! alternating rounds within one process, and the median of the paired ratios — the figure
//! behind `pairs::MAX_LISTED_FRACTION` (model/PERFORMANCE.md, "Listed pairs vs masks").
//! `actions=A` folds the ten synthetic actions into A, so that about 1 / A of a batch's pairs
//! share one. The batches are gathered once, before the rounds, so only the step is timed.

use burn::optim::AdamConfig;
use mtlrp_model::bench::SyntheticData;
use mtlrp_model::first_layer::loss_and_grads;
use mtlrp_model::pairs::PairForm;
use mtlrp_model::*;
use std::time::Instant;

const BATCHES: usize = 20;
const ROUNDS: usize = 40;
const WARM_UP_ROUNDS: usize = 4;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |key: &str| args.iter().find_map(|a| a.strip_prefix(key)?.parse::<usize>().ok());
    let r: usize = args.iter().skip(1).find_map(|a| a.parse().ok()).unwrap_or(8);
    let groups = value("groups=").unwrap_or(r);
    assert!(groups >= 1 && r.is_multiple_of(groups), "groups=G must divide R = {r}");
    let backend = if args.iter().any(|a| a == "flex") { Backend::Flex } else { Backend::Ndarray };
    let device = backend.device().expect("the backend is built").autodiff();

    let mut data: Vec<SyntheticData> = (0..groups).map(|g| SyntheticData::new(80, 100, 768, g as u64)).collect();
    if let Some(a) = value("actions=") {
        data.iter_mut().for_each(|d| d.actions.iter_mut().for_each(|x| *x %= a.max(1) as i64));
    }
    let transitions: Vec<Transitions> = data.iter().map(|d| d.transitions()).collect();
    let stats: Vec<NormStats> = data.iter().map(SyntheticData::stats).collect();
    let indices: Vec<usize> = (0..8000).collect();
    let batches_as = |form: PairForm| -> Vec<Batch> {
        (0..BATCHES)
            .map(|s| {
                let picked = &indices[(s * 700) % 7900..][..100];
                let rows: Vec<GroupRows> = transitions
                    .iter()
                    .zip(&stats)
                    .map(|(data, stats)| GroupRows { data, indices: picked, stats })
                    .collect();
                Batch::gather_as(&rows, form, &device)
            })
            .collect()
    };
    let forms = [batches_as(PairForm::Listed), batches_as(PairForm::Masks)];

    let config = EncoderConfig::Gated(GatedConfig::new());
    let seeds: Vec<u64> = (0..r as u64).collect();
    let weights = LossWeights::new(&vec![LossConfig::new(); r], config.n_gates(), &device).unwrap();
    let mut models = [0, 1].map(|_| Population::init(&config, &seeds, &device).unwrap());
    let mut optims = [0, 1].map(|_| AdamConfig::new().with_epsilon(1e-8).init());
    let mut micros = [Vec::new(), Vec::new()];
    // On a rayon worker thread, as in training (`train::run`).
    rayon::scope(|_| {
        for round in 0..ROUNDS {
            for form in 0..2 {
                let started = Instant::now();
                for batch in &forms[form] {
                    let (_loss, grads) = loss_and_grads(&models[form], batch, &weights);
                    models[form] = optims[form].step(0.005, models[form].clone(), grads);
                }
                if round >= WARM_UP_ROUNDS {
                    micros[form].push(started.elapsed().as_secs_f64() / BATCHES as f64 * 1e6);
                }
            }
        }
    });
    let ratios: Vec<f64> = micros[1].iter().zip(&micros[0]).map(|(masks, listed)| masks / listed).collect();
    let [lower, median, upper] = quartiles(ratios);
    println!(
        "R = {r} in {groups} groups: µs per step, listed {:.0}, masks {:.0}; masks / listed, paired: median {median:.3} \
         (quartiles {lower:.3}–{upper:.3})",
        quartiles(micros[0].clone())[1],
        quartiles(micros[1].clone())[1],
    );
}

/// The lower quartile, the median and the upper quartile of `values`.
fn quartiles(mut values: Vec<f64>) -> [f64; 3] {
    values.sort_by(f64::total_cmp);
    [1, 2, 3].map(|q| values[q * values.len() / 4])
}

//! `cargo bench -p mtlrp-model --bench phases [--features flex] [-- R] [shared | groups=G] [actions=A] [lrp] [masks|listed] [flex]`:
//! microseconds per training step of a population (R members, default 1, each with its own
//! synthetic data unless `shared`, or in G groups of R / G members sharing a batch, the shape
//! of a stage's population of G repetitions with R / G restarts each; B = 100) spent gathering the batch, in forward + loss, in
//! backward and in Adam — the step as the training loop takes it
//! (`first_layer::loss_and_grads`: x · Wᵀ outside autodiff, first-layer gradient by hand).
//! "forward+loss" and "backward" are split by one extra loss evaluation without backward;
//! "loss+grads" is the step's real cost. `masks` or `listed` force the same-action pairs'
//! form (default: chosen per batch).

use burn::optim::AdamConfig;
use mtlrp_model::bench::SyntheticData;
use mtlrp_model::first_layer::loss_and_grads;
use mtlrp_model::loss::loss_of;
use mtlrp_model::pairs::PairForm;
use mtlrp_model::population::project;
use mtlrp_model::*;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let has = |flag: &str| args.iter().any(|a| a == flag);
    let r: usize = args.iter().skip(1).find_map(|a| a.parse().ok()).unwrap_or(1);
    let shared = has("shared");
    let form = if has("masks") {
        PairForm::Masks
    } else if has("listed") {
        PairForm::Listed
    } else {
        PairForm::Auto
    };
    let backend = if has("flex") { Backend::Flex } else { Backend::Ndarray };
    let device = backend.device().expect("the backend is built").autodiff();
    let groups =
        args.iter().find_map(|a| a.strip_prefix("groups=")?.parse().ok()).unwrap_or(if shared { 1 } else { r });
    assert!(groups >= 1 && r.is_multiple_of(groups), "groups=G must divide R = {r}");
    let mut data: Vec<SyntheticData> = (0..groups).map(|g| SyntheticData::new(80, 100, 768, g as u64)).collect();
    // `actions=A` folds the ten actions into A, so that about 1 / A of the pairs share one (greedy
    // policies' data has 25–30 %, model/PERFORMANCE.md, "Listed pairs vs masks").
    if let Some(a) = args.iter().find_map(|a| a.strip_prefix("actions=")?.parse::<i64>().ok()) {
        data.iter_mut().for_each(|d| d.actions.iter_mut().for_each(|x| *x %= a.max(1)));
    }
    let transitions: Vec<Transitions> = data.iter().map(|d| d.transitions()).collect();
    let stats: Vec<NormStats> = data.iter().map(SyntheticData::stats).collect();
    let cfg = if has("lrp") { EncoderConfig::Lrp(LrpConfig::new()) } else { EncoderConfig::Gated(GatedConfig::new()) };
    let seeds: Vec<u64> = (0..r as u64).collect();
    let mut model = Population::init(&cfg, &seeds, &device).unwrap();
    let weights = LossWeights::new(&vec![LossConfig::new(); r], cfg.n_gates(), &device).unwrap();
    let mut optim = AdamConfig::new().with_epsilon(1e-8).init();
    let idx: Vec<usize> = (0..8000).collect();
    let mut t = [0.0f64; 4];
    let (steps, warm_up) = (300, 30);
    rayon::scope(|_| {
        for s in 0..steps {
            let i = &idx[(s * 100 * 7) % 7900..][..100];
            let rows: Vec<GroupRows> =
                transitions.iter().zip(&stats).map(|(data, stats)| GroupRows { data, indices: i, stats }).collect();
            let t0 = Instant::now();
            let batch = Batch::gather_as(&rows, form, &device);
            let t1 = Instant::now();
            // The forward pass alone, as the step computes it (its graph is dropped unused).
            let x = batch.inputs.clone().without_autodiff();
            let z = project(x, model.input_weights.val().without_autodiff()).autodiff().require_grad();
            let _ = loss_of(model.head(z), &model, &batch, &weights);
            let t2 = Instant::now();
            let (_loss, grads) = loss_and_grads(&model, &batch, &weights);
            let t3 = Instant::now();
            model = optim.step(0.005, model, grads);
            let t4 = Instant::now();
            if s >= warm_up {
                t[0] += (t1 - t0).as_secs_f64();
                t[1] += (t2 - t1).as_secs_f64();
                t[2] += (t3 - t2).as_secs_f64();
                t[3] += (t4 - t3).as_secs_f64();
            }
        }
    });
    let n = (steps - warm_up) as f64;
    let us = |x: f64| x / n * 1e6;
    println!(
        "R = {r}{} {form:?}: per step µs: gather {:.0}  forward+loss {:.0}  backward {:.0}  (loss+grads {:.0})  \
         adam {:.0}  => per member epoch {:.4}s",
        if groups == r { String::new() } else { format!(" in {groups} shared-batch groups") },
        us(t[0]),
        us(t[1]),
        us(t[2] - t[1]),
        us(t[2]),
        us(t[3]),
        (t[0] + t[2] + t[3]) / n * 80.0 / r as f64
    );
}

//! Progress bars on stderr, one style for every long-running command. indicatif draws nothing
//! when stderr is not a terminal, so runs under CI, Slurm or a pipe stay quiet.

use indicatif::{ProgressBar, ProgressStyle};
use mtlrp_model::{EpochRecord, TrainObserver, TrainPlan};

/// A bar of `len` steps labelled `message`; `unit` names the steps (e.g. "stages").
pub fn bar(len: u64, message: &str, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    let template = format!("{{msg}} [{{bar:30}}] {{pos}}/{{len}} {unit} {{per_sec}} eta {{eta}}");
    let style = ProgressStyle::with_template(&template).expect("a valid progress template");
    bar.set_style(style.progress_chars("=> "));
    bar.set_message(message.to_string());
    bar
}

/// A bar over training epochs that shows the latest loss; drawn from the first start, when
/// the number of epochs is known.
#[derive(Default)]
pub struct EpochBar(pub Option<ProgressBar>);

impl EpochBar {
    pub fn new() -> Self {
        EpochBar(None)
    }

    pub fn finish_and_clear(&self) {
        if let Some(bar) = &self.0 {
            bar.finish_and_clear();
        }
    }
}

impl TrainObserver for EpochBar {
    fn on_start(&mut self, plan: &TrainPlan) {
        // Restarts each start anew: the bar covers them all.
        match &self.0 {
            Some(bar) => bar.inc_length(plan.epochs as u64),
            None => self.0 = Some(bar(plan.epochs as u64, "training", "epochs")),
        }
    }

    fn on_epoch(&mut self, record: &EpochRecord) {
        if let Some(bar) = &self.0 {
            bar.set_message(format!("training, loss {:.4}", record.train.total));
            bar.inc(1);
        }
    }
}

/// `n` and `noun`, in the plural unless `n` is 1: "1 epoch", "40 epochs" ("policy": "policies").
pub fn count(n: usize, noun: &str) -> String {
    match (n, noun.strip_suffix('y')) {
        (1, _) => format!("1 {noun}"),
        (_, Some(stem)) => format!("{n} {stem}ies"),
        _ => format!("{n} {noun}s"),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn one_is_singular_and_everything_else_plural() {
        assert_eq!(super::count(1, "epoch"), "1 epoch");
        assert_eq!(super::count(0, "epoch"), "0 epochs");
        assert_eq!(super::count(40, "step"), "40 steps");
        assert_eq!((super::count(1, "policy"), super::count(2, "policy")), ("1 policy".into(), "2 policies".into()));
    }
}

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

/// A bar over training epochs that shows the latest loss.
pub struct EpochBar(pub ProgressBar);

impl EpochBar {
    pub fn new() -> Self {
        EpochBar(bar(0, "training", "epochs"))
    }
}

impl Default for EpochBar {
    fn default() -> Self {
        Self::new()
    }
}

impl TrainObserver for EpochBar {
    fn on_start(&mut self, plan: &TrainPlan) {
        // Restarts each start anew: the bar covers them all.
        self.0.inc_length(plan.epochs as u64);
    }

    fn on_epoch(&mut self, record: &EpochRecord) {
        self.0.set_message(format!("training, loss {:.4}", record.train.total));
        self.0.inc(1);
    }
}

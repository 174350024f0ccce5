//! The per-epoch training log of a checkpoint: `train_log.csv` and `loss.png`.

use std::fmt::Write as _;
use std::path::Path;

use mtlrp_model::{EpochRecord, TERM_NAMES};

use crate::config::EncoderKind;
use crate::error::Result;
use crate::plot::{line_chart, Labels, Series};

/// One row per restart and epoch: every training term (unweighted) and the weighted total that
/// training minimises, then the same on the validation split.
pub fn log_csv(histories: &[Vec<EpochRecord>]) -> String {
    let mut names: Vec<String> = TERM_NAMES.iter().map(|n| format!("{n}_unweighted")).collect();
    names.push("total_weighted".into());
    let mut out = String::from("restart,epoch,steps,seconds");
    for prefix in ["train", "validation"] {
        for n in &names {
            write!(out, ",{prefix}_{n}").expect("writing to a String");
        }
    }
    out.push('\n');
    for (restart, history) in histories.iter().enumerate() {
        for r in history {
            write!(out, "{restart},{},{},{:.6}", r.epoch, r.steps, r.seconds).expect("writing to a String");
            let validation = r.validation.as_ref().map(|v| v.as_array());
            for values in [Some(r.train.as_array()), validation] {
                for i in 0..names.len() {
                    match values {
                        Some(v) => write!(out, ",{:.8}", v[i]),
                        None => write!(out, ","),
                    }
                    .expect("writing to a String");
                }
            }
            out.push('\n');
        }
    }
    out
}

/// The training loss of every restart over the epochs (the kept one's validation loss too),
/// of an encoder trained with `method`.
pub fn loss_curve(path: &Path, histories: &[Vec<EpochRecord>], kept: usize, method: EncoderKind) -> Result<()> {
    let mut series: Vec<Series> = histories
        .iter()
        .enumerate()
        .map(|(r, history)| Series {
            name: match (histories.len(), r == kept) {
                (1, _) => "training loss".into(),
                (_, true) => format!("training loss, restart {r} (kept)"),
                (_, false) => format!("training loss, restart {r}"),
            },
            points: history.iter().map(|e| (e.epoch as f64, e.train.total)).collect(),
            ..Series::default()
        })
        .collect();
    let history = &histories[kept];
    if history.iter().all(|r| r.validation.is_some()) && !history.is_empty() {
        series.push(Series {
            name: "validation loss".into(),
            points: history.iter().map(|r| (r.epoch as f64, r.validation.as_ref().map_or(0.0, |v| v.total))).collect(),
            ..Series::default()
        });
    }
    let note = "validation: after each epoch, on the held-out episodes (fewer pairs); training: the mean during it";
    let title = match method {
        EncoderKind::Mtlrp => "MT-LRP training",
        EncoderKind::Lrp => "LRP training",
    };
    let labels = Labels { note: Some(note), ..Labels::new(title, "epoch", "weighted loss") };
    line_chart(path, &labels, &series)
}

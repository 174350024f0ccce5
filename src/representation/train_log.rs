//! The per-epoch training log of a checkpoint: `train_log.csv` and `loss.png`.

use std::fmt::Write as _;
use std::path::Path;

use mtlrp_model::{EpochRecord, TERM_NAMES};

use crate::error::Result;
use crate::plot::{line_chart, Labels, Series};

/// One row per epoch: every training term, then every validation term.
pub fn log_csv(history: &[EpochRecord]) -> String {
    let mut names: Vec<String> = TERM_NAMES.iter().map(|n| n.to_string()).collect();
    names.push("total".into());
    let mut out = String::from("epoch,steps,seconds");
    for prefix in ["train", "validation"] {
        for n in &names {
            write!(out, ",{prefix}_{n}").expect("writing to a String");
        }
    }
    out.push('\n');
    for r in history {
        write!(out, "{},{},{:.6}", r.epoch, r.steps, r.seconds).expect("writing to a String");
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
    out
}

pub fn loss_curve(path: &Path, history: &[EpochRecord]) -> Result<()> {
    let mut series = vec![Series {
        name: "training loss".into(),
        points: history.iter().map(|r| (r.epoch as f64, r.train.total)).collect(),
        band: None,
    }];
    if history.iter().all(|r| r.validation.is_some()) && !history.is_empty() {
        series.push(Series {
            name: "validation loss".into(),
            points: history.iter().map(|r| (r.epoch as f64, r.validation.as_ref().map_or(0.0, |v| v.total))).collect(),
            band: None,
        });
    }
    line_chart(path, &Labels { title: "MT-LRP training", x: "epoch", y: "weighted loss" }, &series)
}

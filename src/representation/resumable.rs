//! `mtlrp train` as a training that can be stopped and resumed.
//!
//! While it runs, the checkpoint folder is rewritten (atomically, at most every
//! [`WRITE_INTERVAL`], and at a stop) with the checkpoint of the last finished epoch: the
//! restart with the lowest training loss so far, `train_log.csv` of every restart, `meta.json`
//! with `unfinished` set, and a `resume/` folder holding the population's weights, Adam's state
//! and the records so far ([`mtlrp_model::Snapshot`]) with `resume.json`, the config, data and
//! seed it belongs to. Ctrl-C sets [`STOP`]; the training ends after the current Adam step,
//! writes what it has, and `--resume` continues from that epoch to the bits an uninterrupted
//! training gives. The finished checkpoint has no `resume/`. Every shape resumes, φ_pre MLPs
//! included: all train as populations.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use burn::tensor::Device;
use mtlrp_model::{EpochRecord, Restarts, Snapshot, TrainObserver, TrainPlan};
use serde::{Deserialize, Serialize};

use super::checkpoint::{self, DatasetMeta, Unfinished, RESUME_DIR};
use super::train_log::log_csv;
use super::training::{meta_of, resume_encoder, save_trained, train_encoder, EncoderTraining, Kept};
use crate::config::{differing_keys, Config, EncoderKind};
use crate::error::{Error, Result};
use crate::io::{read_json, write_json, write_text};
use crate::progress::EpochBar;

/// Set by the Ctrl-C handler: the training stops after its current Adam step.
pub static STOP: AtomicBool = AtomicBool::new(false);

/// How often, at most, a running training rewrites its checkpoint (it always does at a stop).
pub const WRITE_INTERVAL: Duration = Duration::from_secs(5);

const KEY_FILE: &str = "resume.json";

/// What a stopped training must be resumed with: written beside its snapshot.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ResumeKey {
    method: EncoderKind,
    seed: u64,
    dataset: DatasetMeta,
    /// The resolved config, as `config.json` holds it.
    config: Config,
}

/// How a training into a checkpoint folder ended (a stop is an error).
pub enum Outcome {
    /// Trained to the end and saved.
    Trained(Box<Restarts>),
    /// `--resume` found the training finished already: nothing was done.
    AlreadyFinished,
}

/// Trains `input` into the checkpoint folder `out`, writing the last finished epoch as it goes.
/// With `resume`, a stopped training in `out` is continued (it must have the same config, data,
/// method and seed), a finished one is left as it is, and an empty `out` starts anew.
/// A stop (Ctrl-C) is [`Error::Stopped`], with the checkpoint of the last finished epoch kept.
pub fn train_into(
    input: EncoderTraining,
    kind: EncoderKind,
    device: &Device,
    out: &Path,
    resume: bool,
    force: bool,
) -> Result<Outcome> {
    let key =
        ResumeKey { method: kind, seed: input.seed, dataset: DatasetMeta::of(input.data), config: input.cfg.clone() };
    let snapshot = if resume { stopped_training(out, &key, input, kind, device)? } else { None };
    if resume && snapshot.is_none() && finished_training(out, &key)? {
        return Ok(Outcome::AlreadyFinished);
    }
    if snapshot.is_none() {
        checkpoint::check_output(out, force)?;
    }
    let mut writer = Writer::new(out, &key, input, kind, snapshot.as_ref().map(Snapshot::epoch));
    let trained = match snapshot {
        Some(snapshot) => resume_encoder(input, kind, device, &mut writer, snapshot),
        None => train_encoder(input.cfg, kind, input.data, input.seed, device, &mut writer),
    };
    writer.bar.finish_and_clear();
    if let Some(e) = writer.error.take() {
        return Err(e);
    }
    match trained {
        Ok(trained) => {
            let meta = super::training::meta_for(&trained, kind, input.data, input.seed);
            save_trained(out, &trained, &meta, input.cfg)?;
            Ok(Outcome::Trained(Box::new(trained)))
        }
        Err(Error::Stopped(_)) => Err(Error::Stopped(writer.stop_message(out)?)),
        Err(e) => Err(e),
    }
}

/// The snapshot of a stopped training of `key` in `out`; `None` if `out` holds none. A stopped
/// training of another config, data, method or seed is an error that names the difference.
fn stopped_training(
    out: &Path,
    key: &ResumeKey,
    input: EncoderTraining,
    kind: EncoderKind,
    device: &Device,
) -> Result<Option<Snapshot>> {
    let dir = out.join(RESUME_DIR);
    if !dir.is_dir() {
        return Ok(None);
    }
    let stored = read_resume_key(&dir.join(KEY_FILE))?;
    check_same(out, &stored, key)?;
    let shape = input.cfg.model.encoder(kind, input.data.observation_len());
    let snapshot = Snapshot::load(&dir, &shape, device)
        .map_err(|e| Error::Checkpoint { path: dir.clone(), message: format!("cannot read the snapshot: {e}") })?;
    Ok(Some(snapshot))
}

/// Whether `out` holds the finished training of `key` (an error if it holds another).
fn finished_training(out: &Path, key: &ResumeKey) -> Result<bool> {
    if !out.join("meta.json").is_file() {
        return Ok(false);
    }
    let meta: checkpoint::Meta = read_json(&out.join("meta.json"))?;
    let path = out.join("config.json");
    let config = Config::from_stored(read_json(&path)?)
        .map_err(|e| Error::Json { path: path.clone(), message: e.to_string() })?;
    let stored = ResumeKey { method: meta.method, seed: meta.seed, dataset: meta.dataset, config };
    check_same(out, &stored, key)?;
    Ok(true)
}

/// The key of `resume.json`, its config read as [`Config::from_stored`].
fn read_resume_key(path: &Path) -> Result<ResumeKey> {
    let mut value: serde_json::Value = read_json(path)?;
    if let Some(config) = value.get_mut("config") {
        Config::upgrade_stored(config);
    }
    serde_json::from_value(value).map_err(|e| Error::Json { path: path.to_path_buf(), message: e.to_string() })
}

fn check_same(out: &Path, stored: &ResumeKey, key: &ResumeKey) -> Result<()> {
    let differs = |what: String| {
        Err(Error::input(
            format!("--resume {}", out.display()),
            format!("the training there has {what}; resume with what it was started with, or --force to start over"),
        ))
    };
    if stored.method != key.method {
        return differs(format!("method {:?}, not {:?}", stored.method, key.method));
    }
    if stored.seed != key.seed {
        return differs(format!("--seed {}, not {}", stored.seed, key.seed));
    }
    if stored.dataset != key.dataset {
        return differs(format!(
            "other data ({} rows, fingerprint {})",
            stored.dataset.rows, stored.dataset.fingerprint
        ));
    }
    // Compared as JSON, whose numbers are the f32 values as written: a config read back from a
    // file equals the one it was written from.
    let json = |c: &Config| serde_json::to_value(c).expect("a config serialises");
    let keys = differing_keys(&json(&stored.config), &json(&key.config));
    if !keys.is_empty() {
        return differs(format!("another config (keys {})", keys.join(", ")));
    }
    Ok(())
}

/// The observer of a resumable training: the progress bar, the stop flag, and the checkpoint of
/// the last finished epoch, written every [`WRITE_INTERVAL`] and at the end.
struct Writer<'a> {
    out: &'a Path,
    key: &'a ResumeKey,
    input: EncoderTraining<'a>,
    kind: EncoderKind,
    bar: EpochBar,
    planned_epochs: usize,
    /// The latest snapshot not yet written, and when one was last written.
    pending: Option<Snapshot>,
    written: Option<(Instant, usize)>,
    error: Option<Error>,
}

impl<'a> Writer<'a> {
    /// A writer for a training into `out`, resumed from the snapshot of `resumed_epoch`, which
    /// `out` holds (so the next write is due only after [`WRITE_INTERVAL`]).
    fn new(
        out: &'a Path,
        key: &'a ResumeKey,
        input: EncoderTraining<'a>,
        kind: EncoderKind,
        resumed_epoch: Option<usize>,
    ) -> Self {
        let written = resumed_epoch.map(|epoch| (Instant::now(), epoch));
        Self { out, key, input, kind, bar: EpochBar::new(), planned_epochs: 0, pending: None, written, error: None }
    }

    /// Writes the pending snapshot, and says where the stopped training stands.
    fn stop_message(&mut self, out: &Path) -> Result<String> {
        if let Some(snapshot) = self.pending.take() {
            self.write(snapshot)?;
        }
        Ok(match self.written {
            Some((_, epoch)) => format!(
                "stopped: {} holds the checkpoint of epoch {epoch} of {}; the same command with --resume continues it",
                out.display(),
                self.planned_epochs
            ),
            None => "stopped before the first epoch finished: nothing was written".into(),
        })
    }

    /// The checkpoint of `snapshot`'s epoch, with `resume/`, in place of `out`.
    fn write(&mut self, snapshot: Snapshot) -> Result<()> {
        let last_loss =
            |r: usize| snapshot.history(r).last().map(|h| h.train.total).filter(|_| !snapshot.has_failed(r));
        let losses: Vec<Option<f64>> = (0..snapshot.len()).map(last_loss).collect();
        let kept = (0..snapshot.len())
            .filter(|&r| losses[r].is_some())
            .min_by(|&a, &b| losses[a].unwrap_or(f64::INFINITY).total_cmp(&losses[b].unwrap_or(f64::INFINITY)));
        let Some(kept) = kept else { return Ok(()) }; // every restart failed: nothing to keep
        let encoder = snapshot.member(kept);
        let history = snapshot.history(kept).to_vec();
        let histories: Vec<Vec<EpochRecord>> = (0..snapshot.len()).map(|r| snapshot.history(r).to_vec()).collect();
        let epoch = snapshot.epoch();
        let kept_record = Kept { encoder: &encoder, history: &history, restart: kept };
        let mut meta =
            meta_of(kept_record, losses[kept].unwrap_or_default(), losses, self.kind, self.input.data, self.input.seed);
        meta.unfinished = Some(Unfinished {
            planned_epochs: self.planned_epochs,
            note: "final_loss and restart_final_losses hold each restart's mean training loss of its last epoch".into(),
        });
        let key = self.key;
        checkpoint::save_with(self.out, &encoder, &meta, self.input.cfg, |staged| {
            write_text(&staged.join("train_log.csv"), &log_csv(&histories))?;
            let dir = staged.join(RESUME_DIR);
            std::fs::create_dir(&dir).map_err(|e| Error::io(&dir, e))?;
            write_json(&dir.join(KEY_FILE), key)?;
            snapshot.save(&dir).map_err(|e| Error::Write { path: dir.clone(), message: e.to_string() })
        })?;
        self.written = Some((Instant::now(), epoch));
        Ok(())
    }
}

impl TrainObserver for Writer<'_> {
    fn on_start(&mut self, plan: &TrainPlan) {
        self.planned_epochs = plan.epochs;
        self.bar.on_start(plan);
    }

    fn on_epoch(&mut self, record: &EpochRecord) {
        self.bar.on_epoch(record);
    }

    fn stop_signal(&self) -> Option<&AtomicBool> {
        Some(&STOP)
    }

    fn wants_snapshots(&self) -> bool {
        true
    }

    fn on_snapshot(&mut self, snapshot: Snapshot) {
        let due = self.written.is_none_or(|(at, _)| at.elapsed() >= WRITE_INTERVAL);
        if !due {
            self.pending = Some(snapshot);
            return;
        }
        self.pending = None;
        if let Err(e) = self.write(snapshot) {
            // Training on without a way to resume would lose the user's time: stop here.
            self.error = Some(e);
            STOP.store(true, Ordering::Relaxed);
        }
    }
}

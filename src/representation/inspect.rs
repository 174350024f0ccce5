//! What a trained encoder learned: Fig. 4 (states, marker per true task, colour per most
//! active gate), Fig. 6 (φ's weights as images) and `gates.json` (how well χ finds the tasks).

use image::{Rgb, RgbImage};
use ndarray::Array2;
use serde::Serialize;
use std::path::{Path, PathBuf};

use mtlrp_model::{gate_metrics, Encoder, GateMetrics, Net};

use super::geometry::{geometry, StateGeometry};
use super::learned::{argmax_rows, LearnedEncoder};
use super::position_fit::{mean_position_r2, min_position_r2, task_fits, TaskFit};
use super::EncoderInput;
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::io::write_json;
use crate::plot::{annotated_image, scatter_grid, Panel, ScatterPoint};

/// `gates.json`.
#[derive(Debug, Clone, Serialize)]
pub struct GateReport {
    pub n_gates: usize,
    /// Purity of the argmax-gate assignment against the true tasks, mean χ entropy (nats),
    /// gates used and normalised mutual information.
    #[serde(flatten)]
    pub metrics: GateMetricsJson,
    /// Rows per (gate, task): `counts[gate][task]`.
    pub counts: Vec<Vec<usize>>,
    /// The R² of the controlled car's position (and of each uncontrolled car's) from the
    /// states, per task (see [`super::position_fit`]); empty without ground-truth positions.
    pub per_task: Vec<TaskFit>,
    /// The mean and the smallest of the per-task position R²; where known.
    pub position_r2: Option<f64>,
    pub min_position_r2: Option<f64>,
    /// Whether each task's states form a ring, and how much of them the position and the task
    /// explain (see [`super::geometry`]); None without ground-truth positions.
    pub geometry: Option<StateGeometry>,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct GateMetricsJson {
    pub purity: f64,
    pub mean_entropy_nats: f64,
    pub gates_used: usize,
    pub nmi: f64,
}

impl From<GateMetrics> for GateMetricsJson {
    fn from(m: GateMetrics) -> Self {
        GateMetricsJson { purity: m.purity, mean_entropy_nats: m.mean_entropy, gates_used: m.gates_used, nmi: m.nmi }
    }
}

/// Gate metrics of χ on rows with known tasks.
pub fn gate_report(gates: &Array2<f32>, tasks: &[i64]) -> GateReport {
    let n_gates = gates.ncols();
    let flat = gates.as_standard_layout();
    let metrics = gate_metrics(flat.as_slice().expect("standard layout"), n_gates, tasks).into();
    let n_tasks = tasks.iter().copied().max().map_or(0, |m| m as usize + 1);
    let mut counts = vec![vec![0; n_tasks]; n_gates];
    for (g, &t) in argmax_rows(gates).into_iter().zip(tasks) {
        counts[g][t as usize] += 1;
    }
    GateReport {
        n_gates,
        metrics,
        counts,
        per_task: Vec::new(),
        position_r2: None,
        min_position_r2: None,
        geometry: None,
    }
}

/// What [`inspect`] measured and wrote.
#[derive(Debug)]
pub struct Inspection {
    pub report: GateReport,
    pub written: Vec<PathBuf>,
}

impl GateReport {
    /// One line for the gate and one per task: the position fits and srl-zoo's scores.
    pub fn summary(&self) -> Vec<String> {
        let m = &self.metrics;
        let mut lines =
            vec![format!("gates: purity {:.3}, NMI {:.3}, {} of {} used", m.purity, m.nmi, m.gates_used, self.n_gates)];
        for fit in &self.per_task {
            let gtc: Vec<String> = fit.gtc.iter().map(|&g| decimals(g, 3)).collect();
            lines.push(format!(
                "task {}: {} rows, position R² {} (kNN {}), KNN-MSE {}, GTC [{}] (mean {})",
                fit.affine.task,
                fit.affine.rows,
                decimals(fit.affine.position_r2, 3),
                decimals(fit.position_knn_r2, 3),
                decimals(fit.knn_mse, 4),
                gtc.join(", "),
                decimals(fit.gtc_mean, 3)
            ));
        }
        if let Some(g) = &self.geometry {
            lines.push(format!(
                "states from the position: R² {}; from the position and the task: {}; ring centres {} radii apart",
                decimals(g.from_position_r2, 3),
                decimals(g.from_position_and_task_r2, 3),
                decimals(g.centre_separation, 2)
            ));
            for ring in &g.per_task {
                lines.push(format!(
                    "task {} states: radial spread {}, lap phase coherence {}, R² from its position {}",
                    ring.task,
                    decimals(ring.radial_spread, 3),
                    decimals(ring.lap_phase_coherence, 3),
                    decimals(ring.from_position_r2, 3)
                ));
            }
        }
        lines
    }
}

/// `v` with `digits` decimals, or "–" where it is undefined (NaN: too few rows, a state that is
/// not 2-D, a constant column).
pub fn decimals(v: f64, digits: usize) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        format!("{v:.digits$}")
    }
}

/// Writes `fig4-states.png`, `fig6-weights.png` (where φ is linear in the pixels, see
/// [`phi_weights`]) and `gates.json` into `out`.
pub fn inspect(encoder: &LearnedEncoder, data: &Dataset, out: &Path) -> Result<Inspection> {
    let tasks = data.tasks().map(|t| t.to_vec()).ok_or_else(|| {
        Error::input(
            "the dataset",
            "has no ground-truth array `tasks`, which inspecting gates against true tasks needs",
        )
    })?;
    let (states, gates) = encoder.states_and_gates(EncoderInput::of_dataset(data))?;
    let mut report = gate_report(&gates, &tasks);
    // The position fits need the true positions too; purity and NMI only the tasks.
    if let Some(truth) = data.ground_truth.as_ref().filter(|g| g.positions.is_some()) {
        report.per_task = task_fits(&states, truth);
        let affine = report.per_task.iter().map(|f| &f.affine);
        report.position_r2 = Some(mean_position_r2(affine.clone()));
        report.min_position_r2 = Some(min_position_r2(affine));
        report.geometry = geometry(&states, truth);
    }
    let gates_path = out.join("gates.json");
    write_json(&gates_path, &report)?;
    let fig4 = out.join("fig4-states.png");
    states_figure(&fig4, &states, &argmax_rows(&gates), &tasks, encoder.encoder().n_gates())?;
    let mut written = vec![fig4, gates_path];
    // Fig. 6 draws φ's weights on the pixels, which exist only where φ is linear in o.
    if let Some(weights) = phi_weights(encoder.encoder()) {
        let fig6 = out.join("fig6-weights.png");
        let (img, labels) = weights_image(weights, data.observation_len())?;
        annotated_image(&fig6, &img, (LABEL_WIDTH, LABEL_HEIGHT), &labels)?;
        written.insert(1, fig6);
    }
    Ok(Inspection { report, written })
}

/// Fig. 4: the states of every row (colour: most active gate, marker: true task), then one
/// panel per gate in use with only its rows, so that each task's own state can be seen.
fn states_figure(path: &Path, states: &Array2<f32>, gates: &[usize], tasks: &[i64], n_gates: usize) -> Result<()> {
    let second = |r: usize| if states.ncols() > 1 { states[[r, 1]] as f64 } else { 0.0 };
    let point =
        |r: usize| ScatterPoint { x: states[[r, 0]] as f64, y: second(r), colour: gates[r], marker: tasks[r] as usize };
    let mut panels = vec![Panel { title: "all rows".into(), points: (0..states.nrows()).map(point).collect() }];
    for gate in 0..n_gates {
        let rows: Vec<usize> = (0..states.nrows()).filter(|&r| gates[r] == gate).collect();
        if !rows.is_empty() {
            let title = format!("gate {gate} ({} rows)", rows.len());
            panels.push(Panel { title, points: rows.into_iter().map(point).collect() });
        }
    }
    let n_tasks = tasks.iter().copied().max().map_or(0, |m| m as usize + 1);
    let colours: Vec<String> = (0..n_gates).map(|g| format!("gate {g}")).collect();
    let markers: Vec<String> = (0..n_tasks).map(|t| format!("task {t}")).collect();
    scatter_grid(path, ("s₁", "s₂"), &panels, &colours, &markers)
}

/// φ's weights on the inputs, [blocks, M, N] (a block per gate for MT-LRP, one for LRP);
/// `None` for an MT-LRP whose φ_pre is not linear.
fn phi_weights(encoder: &Encoder) -> Option<(Vec<f32>, [usize; 3])> {
    let tensor = match &encoder.net {
        Net::Gated(g) => g.linear_phi_weights()?,
        Net::Lrp(l) => l.w.val().unsqueeze_dim(0),
    };
    let dims = tensor.dims();
    Some((mtlrp_model::f32_values(tensor), dims))
}

/// Margins of Fig. 6 for the row titles (left) and the column titles (top), in pixels.
const LABEL_WIDTH: u32 = 110;
const LABEL_HEIGHT: u32 = 24;

/// Fig. 6 without its margins, and its row and column titles in the coordinates of the whole
/// figure.
type Figure6 = (RgbImage, Vec<(String, (i32, i32))>);

/// Fig. 6: for each block (gate), a row per state dimension and a column per RGB channel, each
/// cell the weights over the 16 × 16 image (red positive, blue negative, white zero; scaled
/// per block, the scale in the row title).
fn weights_image((w, [blocks, m, n]): (Vec<f32>, [usize; 3]), n_inputs: usize) -> Result<Figure6> {
    let side = ((n_inputs / 3) as f64).sqrt() as usize;
    if side * side * 3 != n_inputs {
        let message = format!("weights can be drawn only for square RGB observations, not width {n_inputs}");
        return Err(Error::input("Fig. 6 of this encoder", message));
    }
    let zoom = 8usize;
    let cell = side * zoom + 4;
    let gap = 12;
    let width = 3 * cell + 4;
    let height = blocks * (m * cell + gap) + 4;
    let mut img = RgbImage::from_pixel(width as u32, height as u32, Rgb([255, 255, 255]));
    let (left, top) = (LABEL_WIDTH as i32, LABEL_HEIGHT as i32);
    let mut labels: Vec<(String, (i32, i32))> = ["red", "green", "blue"]
        .iter()
        .enumerate()
        .map(|(c, name)| (name.to_string(), (left + (c * cell + cell / 2) as i32 - 16, 4)))
        .collect();
    for b in 0..blocks {
        let block = &w[b * m * n..(b + 1) * m * n];
        let scale = block.iter().fold(0.0f32, |a, v| a.max(v.abs())).max(1e-12);
        for i in 0..m {
            let row_y = top + (b * (m * cell + gap) + i * cell + cell / 2) as i32;
            let name = if blocks > 1 { format!("gate {b}, s{}", i + 1) } else { format!("s{}", i + 1) };
            labels.push((name, (4, row_y - 16)));
            labels.push((format!("|w| ≤ {scale:.3}"), (4, row_y + 2)));
            for c in 0..3 {
                let (x0, y0) = (c * cell + 2, b * (m * cell + gap) + i * cell + 2);
                frame(&mut img, (x0 - 1, y0 - 1), side * zoom + 2);
                for y in 0..side * zoom {
                    for x in 0..side * zoom {
                        let v = block[i * n + ((y / zoom) * side + x / zoom) * 3 + c] / scale;
                        img.put_pixel((x0 + x) as u32, (y0 + y) as u32, diverging(v));
                    }
                }
            }
        }
    }
    Ok((img, labels))
}

/// The colour of the frame around each cell of Fig. 6, which marks its edge where the
/// weights there are near zero (white).
const FRAME: Rgb<u8> = Rgb([110, 110, 110]);

/// A one-pixel [`FRAME`] square of outer side `side` with its top left corner at `(x0, y0)`.
fn frame(img: &mut RgbImage, (x0, y0): (usize, usize), side: usize) {
    for t in 0..side {
        for (x, y) in [(x0 + t, y0), (x0 + t, y0 + side - 1), (x0, y0 + t), (x0 + side - 1, y0 + t)] {
            img.put_pixel(x as u32, y as u32, FRAME);
        }
    }
}

/// Blue (−1) – white (0) – red (+1).
fn diverging(v: f32) -> Rgb<u8> {
    let v = v.clamp(-1.0, 1.0);
    let fade = |a: f32| (255.0 * (1.0 - a)).round() as u8;
    if v >= 0.0 {
        Rgb([255, fade(v), fade(v)])
    } else {
        Rgb([fade(-v), fade(-v), 255])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Zero weights draw white cells; each cell has its frame, so its edge shows.
    #[test]
    fn every_cell_of_fig6_has_a_frame() {
        let (m, n) = (2, 768);
        let (img, _) = weights_image((vec![0.0; m * n], [1, m, n]), n).unwrap();
        let cell = 16 * 8 + 4;
        for (c, i) in [(0, 0), (1, 0), (2, 1)] {
            let (x0, y0) = ((c * cell + 1) as u32, (i * cell + 1) as u32);
            let inside = 16 * 8 + 1;
            for (x, y) in [(x0, y0), (x0 + inside, y0), (x0, y0 + inside), (x0 + inside, y0 + inside), (x0 + 60, y0)] {
                assert_eq!(*img.get_pixel(x, y), FRAME, "cell ({c}, {i}) at ({x}, {y})");
            }
            assert_eq!(*img.get_pixel(x0 + 60, y0 + 60), Rgb([255, 255, 255]), "zero weight is white");
        }
    }

    /// A 4-D state has no rings and one task no second centre: the summary says "–", not NaN.
    #[test]
    fn the_summary_prints_undefined_numbers_as_a_dash() {
        let (n, m) = (40, 4);
        let states = Array2::from_shape_fn((n, m), |(r, j)| ((r * (j + 2)) as f32 * 0.37).sin());
        let truth = crate::dataset::GroundTruthArrays {
            positions: Some(Array2::from_shape_fn((n, 2), |(r, j)| ((r + j) as f32 * 0.21).cos())),
            tasks: Some(ndarray::Array1::zeros(n)),
            progress: None,
            distractors: None,
        };
        let mut report =
            gate_report(&Array2::from_elem((n, 1), 1.0), truth.tasks.as_ref().unwrap().as_slice().unwrap());
        report.per_task = task_fits(&states, &truth);
        report.geometry = geometry(&states, &truth);
        let lines = report.summary().join("\n");
        assert!(lines.contains("ring centres – radii apart") && lines.contains("radial spread –"), "{lines}");
        assert!(!lines.contains("NaN"), "{lines}");
        assert_eq!(decimals(0.12345, 3), "0.123");
    }
}

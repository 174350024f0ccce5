//! Datasets in the folder layout of srl-zoo and the S-RL Toolbox (robotics-rl-srl), read into
//! mtlrp's rows.
//!
//! A folder holds
//!
//! | file | arrays |
//! | --- | --- |
//! | `preprocessed_data.npz` | `episode_starts` [n] bool, `actions` [n] int, `rewards` [n]: the reward that followed `actions[t]` |
//! | `ground_truth.npz` | `images_path` [n] str, `ground_truth_states` [n, d] or [n] (older files: `arm_states`), `target_positions` [episodes, d] |
//! | `record_000/frame000000.jpg`, … | the frame of each row; `images_path` names it relative to the folder above the dataset, without `.jpg` |
//!
//! The toolbox writes no frame after an episode's last action, so mtlrp, whose row t + 1
//! holds the reward of action t, cannot keep that last reward: an episode of k rows keeps
//! k − 1 rewards. `ground_truth_states` become `positions` (the true state that `inspect`'s
//! fits compare with); `target_positions` are not carried (mtlrp has no per-episode goal).

use image::RgbImage;
use ndarray::{Array1, Array2, Axis};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

use super::arrays::ArrayReader;
use super::{Dataset, GroundTruthArrays};
use crate::error::{Error, Result};

/// One srl-zoo folder as rows of task `task`, each frame shrunk to `size` × `size` RGB by
/// area averaging (what srl-zoo's own preprocessing, OpenCV's `INTER_AREA`, does).
pub fn read(dir: &Path, task: i64, size: usize) -> Result<Dataset> {
    let data_path = dir.join("preprocessed_data.npz");
    let mut data = ArrayReader::open(&data_path)?;
    let episode_starts = data.bool_1d("episode_starts")?;
    let actions = data.int_1d("actions")?;
    let srl_rewards = data.float_1d("rewards")?;
    let truth_path = dir.join("ground_truth.npz");
    let mut truth = ArrayReader::open(&truth_path)?;
    let images_path = truth.strings("images_path")?;
    let states_key = ["ground_truth_states", "arm_states"].into_iter().find(|k| truth.has(k));
    let positions = states_key.map(|k| truth.float_columns(k)).transpose()?;

    let n = episode_starts.len();
    let lengths = [
        (&data_path, "actions", actions.len()),
        (&data_path, "rewards", srl_rewards.len()),
        (&truth_path, "images_path", images_path.len()),
        (&truth_path, states_key.unwrap_or("ground_truth_states"), positions.as_ref().map_or(n, |p| p.nrows())),
    ];
    for (path, array, len) in lengths {
        if len != n {
            return Err(Error::dataset(path, array, format!("has {len} rows but `episode_starts` has {n}")));
        }
    }
    if n == 0 || !episode_starts[0] {
        let message = "expected the first row to start an episode (and at least one row)";
        return Err(Error::dataset(&data_path, "episode_starts", message));
    }
    let frames = Frames::locate(dir, &truth_path, &images_path)?;
    let observations = frames.read_all(size)?;
    // mtlrp's rewards[t] follows actions[t − 1]; srl-zoo's rewards[t] follows actions[t].
    let rewards = Array1::from_shape_fn(n, |t| if episode_starts[t] { 0.0 } else { srl_rewards[t - 1] });
    let ground_truth =
        GroundTruthArrays { positions, tasks: Some(Array1::from_elem(n, task)), progress: None, distractors: None };
    let dataset =
        Dataset { observations, actions, rewards, episode_starts, ground_truth: Some(ground_truth), scenario: None };
    dataset.check(&data_path)?;
    Ok(dataset)
}

/// The folders `dirs` one after another, folder i as task i.
pub fn read_tasks(dirs: &[PathBuf], size: usize) -> Result<Dataset> {
    let parts = dirs.iter().enumerate().map(|(task, dir)| read(dir, task as i64, size)).collect::<Result<Vec<_>>>()?;
    concatenate(dirs, parts)
}

/// Rows of `parts` in order; their true states must have one width (or all be absent).
fn concatenate(dirs: &[PathBuf], parts: Vec<Dataset>) -> Result<Dataset> {
    let width = |d: &Dataset| d.positions().map(|p| p.ncols());
    if let Some(i) = parts.iter().position(|p| width(p) != width(&parts[0])) {
        let describe = |w: Option<usize>| w.map_or("none".to_string(), |w| format!("{w} columns"));
        let message = format!(
            "holds true states of {}, but {} holds {}; folders given together must agree",
            describe(width(&parts[i])),
            dirs[0].display(),
            describe(width(&parts[0]))
        );
        return Err(Error::dataset(&dirs[i].join("ground_truth.npz"), "ground_truth_states", message));
    }
    let stack = |rows: Vec<ndarray::ArrayView2<f32>>| ndarray::concatenate(Axis(0), &rows).expect("equal widths");
    let observations = stack(parts.iter().map(|p| p.observations.view()).collect());
    let positions =
        width(&parts[0]).map(|_| stack(parts.iter().filter_map(|p| p.positions()).map(|p| p.view()).collect()));
    let tasks = parts.iter().filter_map(|p| p.tasks()).flatten().copied().collect();
    Ok(Dataset {
        observations,
        actions: parts.iter().flat_map(|p| p.actions.iter().copied()).collect(),
        rewards: parts.iter().flat_map(|p| p.rewards.iter().copied()).collect(),
        episode_starts: parts.iter().flat_map(|p| p.episode_starts.iter().copied()).collect(),
        ground_truth: Some(GroundTruthArrays { positions, tasks: Some(tasks), progress: None, distractors: None }),
        scenario: None,
    })
}

/// Where each row's frame is on disk.
struct Frames {
    files: Vec<PathBuf>,
    truth_path: PathBuf,
}

impl Frames {
    /// `images_path` entries are relative to the folder above the dataset (srl-zoo's `data/`)
    /// and begin with the dataset's name; a folder that was renamed or moved is found through
    /// the rest of the path. The first row decides which reading holds for all.
    fn locate(dir: &Path, truth_path: &Path, images_path: &[String]) -> Result<Frames> {
        let file = |entry: &str| {
            let stem = entry.split(".jpg").next().unwrap_or(entry);
            format!("{stem}.jpg")
        };
        let above = dir.parent().unwrap_or(Path::new(".")).to_path_buf();
        let inside = |entry: &str| {
            let relative = Path::new(entry).components().skip(1).collect::<PathBuf>();
            dir.join(file(&relative.to_string_lossy()))
        };
        let first = &images_path[0];
        let files: Vec<PathBuf> = if above.join(file(first)).is_file() {
            images_path.iter().map(|e| above.join(file(e))).collect()
        } else if inside(first).is_file() {
            images_path.iter().map(|e| inside(e)).collect()
        } else {
            let message = format!(
                "row 0 names {first:?}, but neither {} nor {} is a file",
                above.join(file(first)).display(),
                inside(first).display()
            );
            return Err(Error::dataset(truth_path, "images_path", message));
        };
        Ok(Frames { files, truth_path: truth_path.to_path_buf() })
    }

    /// Every frame as a row of `size` × `size` × 3 values in [0, 1], row-major, channel last.
    fn read_all(&self, size: usize) -> Result<Array2<f32>> {
        let bar = crate::progress::bar(self.files.len() as u64, "reading frames", "frames");
        let rows = (0..self.files.len())
            .into_par_iter()
            .map(|r| {
                let pixels = self.read(r, size);
                bar.inc(1);
                pixels
            })
            .collect::<Result<Vec<Vec<f32>>>>();
        bar.finish_and_clear();
        let values: Vec<f32> = rows?.into_iter().flatten().collect();
        Ok(Array2::from_shape_vec((self.files.len(), size * size * 3), values).expect("one row per frame"))
    }

    fn read(&self, row: usize, size: usize) -> Result<Vec<f32>> {
        let path = &self.files[row];
        let image = image::open(path).map_err(|e| {
            let message = format!("row {row}: cannot read the frame {}: {e}", path.display());
            Error::dataset(&self.truth_path, "images_path", message)
        })?;
        Ok(area_resize(&image.to_rgb8(), size))
    }
}

/// `image` shrunk (or grown) to `size` × `size` by area averaging: each output pixel is the
/// mean of the source area it covers, partly covered source pixels weighted by their share.
/// Values in [0, 1], row-major, channel last: index (y·size + x)·3 + c.
fn area_resize(image: &RgbImage, size: usize) -> Vec<f32> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let (wx, wy) = (area_weights(w, size), area_weights(h, size));
    let mut out = vec![0.0f32; size * size * 3];
    for (sy, row_weights) in (0..h).map(|sy| (sy, &wy[sy])) {
        for (sx, col_weights) in (0..w).map(|sx| (sx, &wx[sx])) {
            let pixel = image.get_pixel(sx as u32, sy as u32).0;
            for &(y, a) in row_weights {
                for &(x, b) in col_weights {
                    for c in 0..3 {
                        out[(y * size + x) * 3 + c] += a * b * f32::from(pixel[c]) / 255.0;
                    }
                }
            }
        }
    }
    out
}

/// For each of `from` source pixels along an axis, the (output pixel, weight) pairs it adds to
/// when the axis becomes `to` pixels long; each output pixel's weights sum to 1.
fn area_weights(from: usize, to: usize) -> Vec<Vec<(usize, f32)>> {
    // In units of 1 / (from · to), source pixel i spans [i·to, (i + 1)·to) and output pixel j
    // spans [j·from, (j + 1)·from): exact integer overlaps.
    (0..from)
        .map(|i| {
            let (lo, hi) = (i * to, (i + 1) * to);
            (lo / from..hi.div_ceil(from))
                .filter_map(|j| {
                    let overlap = hi.min((j + 1) * from).saturating_sub(lo.max(j * from));
                    (overlap > 0).then(|| (j, overlap as f32 / from as f32))
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_weights_of_three_pixels_into_two_split_the_middle_one() {
        // Output 0 covers source [0, 1.5): all of pixel 0 and half of pixel 1, each weighted by
        // its share of the 1.5 source pixels: 2/3 and 1/3.
        let w = area_weights(3, 2);
        assert_eq!(w[0], vec![(0, 2.0 / 3.0)]);
        assert_eq!(w[1], vec![(0, 1.0 / 3.0), (1, 1.0 / 3.0)]);
        assert_eq!(w[2], vec![(1, 2.0 / 3.0)]);
    }

    #[test]
    fn area_resize_averages_each_block_and_keeps_a_same_size_image() {
        // A 4 × 2 image into 2 × 2: each output is the mean of a 2 × 1 block.
        let values = [[0u8, 10, 20, 30], [40, 50, 60, 70]];
        let image = RgbImage::from_fn(4, 2, |x, y| image::Rgb([values[y as usize][x as usize], 255, 0]));
        let out = area_resize(&image, 2);
        let red: Vec<f32> = out.chunks(3).map(|p| (p[0] * 255.0 * 100.0).round() / 100.0).collect();
        assert_eq!(red, vec![5.0, 25.0, 45.0, 65.0]);
        assert!(out.chunks(3).all(|p| (p[1] - 1.0).abs() < 1e-6 && p[2] == 0.0));
        let same = area_resize(&RgbImage::from_fn(2, 2, |x, y| image::Rgb([(x * 100 + y * 50) as u8, 0, 0])), 2);
        assert_eq!(
            same.iter().step_by(3).map(|v| (v * 255.0).round()).collect::<Vec<_>>(),
            vec![0.0, 100.0, 50.0, 150.0]
        );
    }
}

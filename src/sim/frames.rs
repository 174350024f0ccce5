//! PNGs of what the agent sees: observation frames upscaled so that each pixel is visible, the
//! same scenes at the high render resolution, and a strip of one episode per task.

use image::{Rgb, RgbImage};
use std::path::{Path, PathBuf};

use super::env::SlotCarEnv;
use super::policy::{Observation, Policy, RandomPolicy};
use crate::config::EnvConfig;
use crate::error::Result;
use crate::plot::annotated_image;
use crate::stats::derive_seed;

/// Steps between the frames shown per task, and between the strip's frames.
const FRAME_STEPS: [usize; 4] = [0, 7, 14, 21];
const STRIP_EVERY: usize = 5;
const GRID: Rgb<u8> = Rgb([20, 20, 20]);

/// Writes `frames.png`, `frames-high.png` and `strip.png` into `dir` for a random driver;
/// returns their paths.
pub fn render_frames(cfg: &EnvConfig, seed: u64, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut env = SlotCarEnv::new(cfg);
    let size = cfg.image_size;
    let hi = env.high_size();
    let zoom = (256 / size).max(1);
    let tasks = env.n_tasks();
    let frames = FRAME_STEPS.len();
    let strip_len = cfg.episode_steps.div_ceil(STRIP_EVERY);
    let thumb = (96 / size).max(1);
    let tile = size * zoom + 1;
    let mut low = RgbImage::from_pixel((frames * tile + 1) as u32, (tasks * tile + 1) as u32, GRID);
    let mut high = RgbImage::from_pixel((frames * (hi + 4)) as u32, (tasks * (hi + 4)) as u32, GRID);
    let mut strip =
        RgbImage::from_pixel((strip_len * (size * thumb + 2)) as u32, (tasks * (size * thumb + 2)) as u32, GRID);
    let mut pixels = vec![0.0; env.observation_len()];
    for task in 0..tasks {
        env.reset(task, derive_seed(seed, task as u64, 0));
        let mut rng = rand::SeedableRng::seed_from_u64(derive_seed(seed, task as u64, 1));
        let mut policy = RandomPolicy { n_actions: env.n_actions() };
        for step in 0..cfg.episode_steps {
            env.observe(&mut pixels);
            if let Some(col) = FRAME_STEPS.iter().position(|&s| s == step) {
                // One grid line between magnified pixels makes them countable.
                blit(&mut low, &pixels, size, zoom, col * tile + 1, task * tile + 1, true);
                blit(&mut high, &env.render_high(), hi, 1, col * (hi + 4) + 2, task * (hi + 4) + 2, false);
            }
            if step % STRIP_EVERY == 0 {
                let col = step / STRIP_EVERY;
                blit(
                    &mut strip,
                    &pixels,
                    size,
                    thumb,
                    col * (size * thumb + 2) + 1,
                    task * (size * thumb + 2) + 1,
                    false,
                );
            }
            let truth = env.ground_truth();
            let action = policy.act(&Observation { pixels: &pixels, truth: &truth }, &mut rng);
            env.step(action);
        }
    }
    let strip_steps: Vec<usize> = (0..strip_len).map(|c| c * STRIP_EVERY).collect();
    let figures = [
        ("frames.png", &low, tile, &FRAME_STEPS[..]),
        ("frames-high.png", &high, hi + 4, &FRAME_STEPS[..]),
        ("strip.png", &strip, size * thumb + 2, &strip_steps[..]),
    ];
    let mut written = Vec::new();
    for (name, img, pitch, steps) in figures {
        let path = dir.join(name);
        std::fs::create_dir_all(dir).map_err(|e| crate::error::Error::io(dir, e))?;
        annotated_image(&path, img, (LEFT, TOP), &labels(tasks, pitch, steps))?;
        written.push(path);
    }
    Ok(written)
}

/// Margins for the row titles (left) and column titles (top), in pixels.
const LEFT: u32 = 64;
const TOP: u32 = 22;

/// "task k" beside each row and "step s" (the episode's step) above each column of tiles
/// `pitch` pixels apart.
fn labels(tasks: usize, pitch: usize, steps: &[usize]) -> Vec<(String, (i32, i32))> {
    let (left, top) = (LEFT as i32, TOP as i32);
    let columns = steps.iter().enumerate().map(|(c, s)| {
        let text = if c == 0 { format!("step {s}") } else { s.to_string() };
        (text, (left + (c * pitch) as i32 + 2, 3))
    });
    let rows = (0..tasks).map(|t| (format!("task {t}"), (6, top + (t * pitch + pitch / 2) as i32 - 8)));
    columns.chain(rows).collect()
}

/// Copies an `s × s` RGB float image into `dst` at (x0, y0), each pixel as a `zoom²` block.
fn blit(dst: &mut RgbImage, img: &[f32], s: usize, zoom: usize, x0: usize, y0: usize, grid: bool) {
    for y in 0..s * zoom {
        for x in 0..s * zoom {
            let on_grid = grid && zoom > 2 && (x % zoom == zoom - 1 || y % zoom == zoom - 1);
            let i = ((y / zoom) * s + x / zoom) * 3;
            let colour = if on_grid { GRID } else { Rgb([byte(img[i]), byte(img[i + 1]), byte(img[i + 2])]) };
            dst.put_pixel((x0 + x) as u32, (y0 + y) as u32, colour);
        }
    }
}

fn byte(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

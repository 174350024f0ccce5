//! How a representation's states lie, task by task: the numbers behind the paper's reading of
//! Fig. 6. On the dynamic cue the paper finds LRP with M = 2 "on par" with MT-LRP because its
//! weights filter the car's colour along the track plus a lane offset, so that its states form
//! "two circles", one per lane. In the slot-car tasks the task is the controlled car's lane, so
//! per task here is per lane there. Three questions, each a number:
//!
//! - Does each task's state form a ring? The radial spread of its states around the circle
//!   that fits them best (0 on a circle), and how closely the angle around that circle follows
//!   the lap (1: one turn per lap, at a constant offset).
//! - How much of the states do the car's position and the task explain? The R² of an affine map
//!   from the position to the states, from the position and the task together (the task as
//!   one-hot: a lane offset), and per task from the position alone.
//! - Are the rings apart? The distance between the two nearest ring centres over the mean radius.

use faer::prelude::SolveLstsq;
use ndarray::{Array2, ArrayView1, ArrayView2};
use serde::Serialize;

use super::position_fit::affine_r2;
use crate::dataset::GroundTruthArrays;

/// [`geometry`]'s numbers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StateGeometry {
    pub per_task: Vec<TaskRing>,
    /// R² of the states (mean over state dimensions) from an affine map of the true position,
    /// over all rows.
    pub from_position_r2: f64,
    /// The same from the position and the task (one-hot): the gain over `from_position_r2` is
    /// what a per-task offset adds.
    pub from_position_and_task_r2: f64,
    /// The distance between the two nearest ring centres over the mean ring radius (2-D states
    /// and two or more tasks only; NaN otherwise).
    pub centre_separation: f64,
}

/// One task's states.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskRing {
    pub task: usize,
    pub rows: usize,
    /// R² of this task's states from an affine map of its car's position.
    pub from_position_r2: f64,
    /// The centre and radius of the least-squares circle through the states (2-D states only).
    pub centre: Option<[f64; 2]>,
    pub radius: f64,
    /// The standard deviation of the states' distances from the centre over their mean: 0 on a
    /// ring, about 0.5 or more for a filled disc or a blob.
    pub radial_spread: f64,
    /// The mean resultant length of (angle around the centre ∓ 2π·lap progress), the larger of
    /// the two turning directions: 1 when the state goes round once per lap; NaN without
    /// `progress`.
    pub lap_phase_coherence: f64,
}

/// The geometry of `states` against the ground truth; None without tasks and positions.
pub fn geometry(states: &Array2<f32>, truth: &GroundTruthArrays) -> Option<StateGeometry> {
    let (tasks, positions) = (truth.tasks.as_ref()?, truth.positions.as_ref()?);
    let n_tasks = tasks.iter().copied().max().map_or(0, |m| m.max(-1) + 1) as usize;
    let all: Vec<usize> = (0..states.nrows()).collect();
    let with_task = Array2::from_shape_fn((states.nrows(), positions.ncols() + n_tasks.saturating_sub(1)), |(r, j)| {
        // One-hot without the first task: the affine map's constant stands for it.
        if j < positions.ncols() {
            positions[[r, j]]
        } else {
            f32::from(tasks[r] as usize == j - positions.ncols() + 1)
        }
    });
    let per_task: Vec<TaskRing> = (0..n_tasks)
        .map(|task| {
            let rows: Vec<usize> = all.iter().copied().filter(|&r| tasks[r] == task as i64).collect();
            task_ring(task, states, &rows, positions.view(), truth.progress.as_ref().map(|p| p.view()))
        })
        .collect();
    Some(StateGeometry {
        from_position_r2: affine_r2(positions.view(), &all, states.view()),
        from_position_and_task_r2: affine_r2(with_task.view(), &all, states.view()),
        centre_separation: centre_separation(&per_task),
        per_task,
    })
}

fn task_ring(
    task: usize,
    states: &Array2<f32>,
    rows: &[usize],
    positions: ArrayView2<f32>,
    progress: Option<ArrayView1<f32>>,
) -> TaskRing {
    let from_position_r2 = affine_r2(positions, rows, states.view());
    let circle = (states.ncols() == 2).then(|| fit_circle(states, rows)).flatten();
    let Some((centre, radius)) = circle else {
        let (radius, radial_spread, lap_phase_coherence) = (f64::NAN, f64::NAN, f64::NAN);
        return TaskRing {
            task,
            rows: rows.len(),
            from_position_r2,
            centre: None,
            radius,
            radial_spread,
            lap_phase_coherence,
        };
    };
    let offset = |r: usize| (states[[r, 0]] as f64 - centre[0], states[[r, 1]] as f64 - centre[1]);
    let distances: Vec<f64> = rows.iter().map(|&r| offset(r)).map(|(x, y)| x.hypot(y)).collect();
    let mean = distances.iter().sum::<f64>() / distances.len() as f64;
    let spread = (distances.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / distances.len() as f64).sqrt();
    let lap_phase_coherence = progress.map_or(f64::NAN, |p| {
        let coherence = |sign: f64| {
            let (mut c, mut s) = (0.0, 0.0);
            for &r in rows {
                let (x, y) = offset(r);
                let phase = y.atan2(x) - sign * std::f64::consts::TAU * p[r] as f64;
                (c, s) = (c + phase.cos(), s + phase.sin());
            }
            c.hypot(s) / rows.len() as f64
        };
        coherence(1.0).max(coherence(-1.0))
    });
    TaskRing {
        task,
        rows: rows.len(),
        from_position_r2,
        centre: Some(centre),
        radius,
        radial_spread: spread / mean,
        lap_phase_coherence,
    }
}

/// The least-squares circle through the 2-D states of `rows` (Kåsa's fit: x² + y² + D·x + E·y
/// + F = 0, linear in D, E, F); None with fewer than 3 rows or no circle (collinear states).
fn fit_circle(states: &Array2<f32>, rows: &[usize]) -> Option<([f64; 2], f64)> {
    if rows.len() < 3 {
        return None;
    }
    let point = |i: usize| (states[[rows[i], 0]] as f64, states[[rows[i], 1]] as f64);
    let a = faer::Mat::<f64>::from_fn(rows.len(), 3, |i, j| match j {
        0 => point(i).0,
        1 => point(i).1,
        _ => 1.0,
    });
    let b = faer::Mat::<f64>::from_fn(rows.len(), 1, |i, _| {
        let (x, y) = point(i);
        -(x * x + y * y)
    });
    let solution = a.qr().solve_lstsq(&b);
    let centre = [-solution[(0, 0)] / 2.0, -solution[(1, 0)] / 2.0];
    let radius_squared = centre[0].powi(2) + centre[1].powi(2) - solution[(2, 0)];
    (radius_squared.is_finite() && radius_squared > 0.0).then(|| (centre, radius_squared.sqrt()))
}

/// See [`StateGeometry::centre_separation`].
fn centre_separation(rings: &[TaskRing]) -> f64 {
    let fitted: Vec<(&[f64; 2], f64)> = rings.iter().filter_map(|r| r.centre.as_ref().map(|c| (c, r.radius))).collect();
    if fitted.len() < 2 || fitted.len() < rings.len() {
        return f64::NAN;
    }
    let mean_radius = fitted.iter().map(|(_, r)| r).sum::<f64>() / fitted.len() as f64;
    let mut nearest = f64::INFINITY;
    for (i, (a, _)) in fitted.iter().enumerate() {
        for (b, _) in &fitted[i + 1..] {
            nearest = nearest.min((a[0] - b[0]).hypot(a[1] - b[1]));
        }
    }
    nearest / mean_radius
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array1;
    use std::f64::consts::TAU;

    /// Two tasks whose car goes round a circle of radius 1 (task 0) or 2 (task 1) about the
    /// origin; the states are the position rotated by 90°, scaled by 3 and moved by 10 per task:
    /// two rings of radii 3 and 6, centres 10 apart, the angle one turn per lap.
    fn two_lanes(n: usize) -> (Array2<f32>, GroundTruthArrays) {
        let task = |r: usize| (r >= n / 2) as usize;
        let progress = Array1::from_shape_fn(n, |r| ((r % (n / 2)) as f64 / (n / 2) as f64) as f32);
        let position = |r: usize, j: usize| {
            let (angle, radius) = (TAU * progress[r] as f64, 1.0 + task(r) as f64);
            (if j == 0 { angle.cos() } else { angle.sin() } * radius) as f32
        };
        let positions = Array2::from_shape_fn((n, 2), |(r, j)| position(r, j));
        let states = Array2::from_shape_fn((n, 2), |(r, j)| {
            let rotated = if j == 0 { -position(r, 1) } else { position(r, 0) };
            3.0 * rotated + 10.0 * task(r) as f32
        });
        let tasks = Some(Array1::from_shape_fn(n, |r| task(r) as i64));
        (states, GroundTruthArrays { positions: Some(positions), tasks, progress: Some(progress), distractors: None })
    }

    #[test]
    fn two_offset_rings_are_found_with_their_centres_radii_and_lap_phase() {
        let (states, truth) = two_lanes(400);
        let g = geometry(&states, &truth).unwrap();
        for (ring, (centre, radius)) in g.per_task.iter().zip([([0.0, 0.0], 3.0), ([10.0, 10.0], 6.0)]) {
            let c = ring.centre.unwrap();
            assert!((c[0] - centre[0]).abs() < 1e-4 && (c[1] - centre[1]).abs() < 1e-4, "{ring:?}");
            assert!((ring.radius - radius).abs() < 1e-4, "{ring:?}");
            assert!(ring.radial_spread < 1e-5 && (ring.lap_phase_coherence - 1.0).abs() < 1e-9, "{ring:?}");
            assert!((ring.from_position_r2 - 1.0).abs() < 1e-9, "{ring:?}");
        }
        // Centres √200 apart over a mean radius of 4.5.
        assert!((g.centre_separation - 200f64.sqrt() / 4.5).abs() < 1e-4, "{g:?}");
        // The offset per task is what the position alone cannot give.
        assert!((g.from_position_and_task_r2 - 1.0).abs() < 1e-9 && g.from_position_r2 < 0.9, "{g:?}");
    }

    #[test]
    fn a_filled_disc_is_no_ring_and_shuffled_states_lose_the_lap() {
        let (mut states, truth) = two_lanes(400);
        // Task 0's states at radius 3·(r mod 10 + 1)/10 and angle unrelated to the lap.
        for r in 0..200 {
            let (radius, angle) = (3.0 * ((r % 10) as f64 + 1.0) / 10.0, 2.399 * r as f64);
            states[[r, 0]] = (radius * angle.cos()) as f32;
            states[[r, 1]] = (radius * angle.sin()) as f32;
        }
        let ring = &geometry(&states, &truth).unwrap().per_task[0];
        assert!(ring.radial_spread > 0.3, "{ring:?}");
        assert!(ring.lap_phase_coherence < 0.2, "{ring:?}");
        assert!(ring.from_position_r2 < 0.2, "{ring:?}");
    }
}

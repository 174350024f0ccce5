//! How well a representation's states give where the cars are, judged per task: the R² of the
//! best affine map from the states to the controlled car's true position, and the same for
//! each uncontrolled car (a distractor score). A mean over tasks can hide a task whose state
//! tracks the wrong car, so every figure and claim built on these also reports the minimum.

use faer::prelude::SolveLstsq;
use ndarray::{Array2, ArrayView2};
use serde::Serialize;

use crate::dataset::GroundTruthArrays;

/// The fits of one task's rows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskFit {
    pub task: usize,
    pub rows: usize,
    /// R² of the controlled car's (x, y) from the states (mean over x and y; 1: the states are
    /// an affine image of where the car is). NaN with too few rows to fit.
    pub position_r2: f64,
    /// The same for each uncontrolled car, in car order (empty where the data do not say
    /// where they are).
    pub distractor_r2: Vec<f64>,
    /// R² of the controlled car's position predicted from the states' nearest neighbours
    /// (the mean position of the k = 10 nearest other rows of the task, on up to 2 000 evenly
    /// spaced rows): whether the states hold the position at all, affinely or not. The RL
    /// stage reads states through nearest neighbours too.
    pub position_knn_r2: f64,
}

impl TaskFit {
    /// The largest distractor R² (NaN without distractors).
    pub fn worst_distractor(&self) -> f64 {
        self.distractor_r2.iter().copied().fold(f64::NAN, f64::max)
    }
}

/// One [`TaskFit`] per task of the ground truth, in task order.
/// None without true tasks and positions.
pub fn task_fits(states: &Array2<f32>, truth: &GroundTruthArrays) -> Vec<TaskFit> {
    let (Some(tasks), Some(positions)) = (&truth.tasks, &truth.positions) else { return Vec::new() };
    let n_tasks = tasks.iter().copied().max().map_or(0, |m| m.max(-1) + 1) as usize;
    (0..n_tasks)
        .map(|task| {
            let rows: Vec<usize> = (0..tasks.len()).filter(|&r| tasks[r] == task as i64).collect();
            let distractor_r2 = match &truth.distractors {
                Some(d) => (0..d.ncols() / 2)
                    .map(|car| affine_r2(states, &rows, d.slice(ndarray::s![.., 2 * car..2 * car + 2])))
                    .collect(),
                None => Vec::new(),
            };
            TaskFit {
                task,
                rows: rows.len(),
                position_r2: affine_r2(states, &rows, positions.view()),
                distractor_r2,
                position_knn_r2: knn_r2(states, &rows, positions.view()),
            }
        })
        .collect()
}

/// The smallest position R² over tasks (NaN if any task could not be fitted, or none exist).
pub fn min_position_r2(fits: &[TaskFit]) -> f64 {
    if fits.is_empty() || fits.iter().any(|f| f.position_r2.is_nan()) {
        return f64::NAN;
    }
    fits.iter().map(|f| f.position_r2).fold(f64::INFINITY, f64::min)
}

/// The mean position R² over tasks.
pub fn mean_position_r2(fits: &[TaskFit]) -> f64 {
    fits.iter().map(|f| f.position_r2).sum::<f64>() / fits.len() as f64
}

/// Mean over the columns of `targets` of the R² of a least-squares affine fit from the states
/// of `rows`; NaN with no more rows than parameters.
fn affine_r2(states: &Array2<f32>, rows: &[usize], targets: ArrayView2<f32>) -> f64 {
    let m = states.ncols();
    if rows.len() <= m + 1 {
        return f64::NAN;
    }
    let a = faer::Mat::<f64>::from_fn(rows.len(), m + 1, |i, j| if j < m { states[[rows[i], j]] as f64 } else { 1.0 });
    let y = faer::Mat::<f64>::from_fn(rows.len(), targets.ncols(), |i, j| targets[[rows[i], j]] as f64);
    let fit = &a * a.qr().solve_lstsq(&y);
    mean_r2(rows.len(), targets.ncols(), |i, j| y[(i, j)], |i, j| fit[(i, j)])
}

/// Mean over the `cols` columns of the R² of `predicted` against `truth` over `n` rows,
/// leaving out a column without variance; NaN if none has any.
fn mean_r2(n: usize, cols: usize, truth: impl Fn(usize, usize) -> f64, predicted: impl Fn(usize, usize) -> f64) -> f64 {
    let mut r2 = Vec::with_capacity(cols);
    for j in 0..cols {
        let mean = (0..n).map(|i| truth(i, j)).sum::<f64>() / n as f64;
        let total: f64 = (0..n).map(|i| (truth(i, j) - mean).powi(2)).sum();
        let residual: f64 = (0..n).map(|i| (truth(i, j) - predicted(i, j)).powi(2)).sum();
        if total > 0.0 {
            r2.push(1.0 - residual / total);
        }
    }
    if r2.is_empty() {
        f64::NAN
    } else {
        r2.iter().sum::<f64>() / r2.len() as f64
    }
}

/// Neighbours that predict a row in [`knn_r2`], and the most rows it judges.
const KNN_K: usize = 10;
const KNN_ROWS: usize = 2000;

/// Mean over the columns of `targets` of the R² of predicting each of (up to [`KNN_ROWS`]
/// evenly spaced) `rows` by the mean target of its [`KNN_K`] nearest other rows in state space;
/// NaN with too few rows.
fn knn_r2(states: &Array2<f32>, rows: &[usize], targets: ArrayView2<f32>) -> f64 {
    if rows.len() <= KNN_K {
        return f64::NAN;
    }
    let judged: Vec<usize> =
        (0..rows.len().min(KNN_ROWS)).map(|i| rows[i * rows.len() / rows.len().min(KNN_ROWS)]).collect();
    let cols = targets.ncols();
    let mut predictions = Vec::with_capacity(judged.len());
    for &r in &judged {
        let mut near: Vec<(f32, usize)> = rows
            .iter()
            .filter(|&&o| o != r)
            .map(|&o| (states.row(o).iter().zip(states.row(r)).map(|(a, b)| (a - b) * (a - b)).sum(), o))
            .collect();
        near.select_nth_unstable_by(KNN_K - 1, |a, b| a.0.total_cmp(&b.0));
        let mean = |j: usize| near[..KNN_K].iter().map(|&(_, o)| targets[[o, j]] as f64).sum::<f64>() / KNN_K as f64;
        predictions.push((0..cols).map(mean).collect::<Vec<f64>>());
    }
    mean_r2(judged.len(), cols, |i, j| targets[[judged[i], j]] as f64, |i, j| predictions[i][j])
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array1, Array2};

    /// Two tasks of 50 rows: task 0's states are an affine image of its car's position, task
    /// 1's follow the other car.
    #[test]
    fn each_task_is_judged_on_its_own_and_a_state_on_the_wrong_car_shows_as_a_distractor() {
        let n = 100;
        let car = |r: usize, k: f64| [(r as f64 * 0.37 + k).sin() as f32, (r as f64 * 0.11 + k).cos() as f32];
        let positions = Array2::from_shape_fn((n, 2), |(r, j)| car(r, 0.0)[j]);
        let distractors = Array2::from_shape_fn((n, 2), |(r, j)| car(r, 1.3)[j]);
        let tasks = Array1::from_shape_fn(n, |r| (r >= 50) as i64);
        let states = Array2::from_shape_fn((n, 2), |(r, j)| {
            let source = if r < 50 { positions[[r, j]] } else { distractors[[r, j]] };
            2.0 * source - 0.5
        });
        let truth = GroundTruthArrays {
            positions: Some(positions),
            tasks: Some(tasks),
            progress: None,
            distractors: Some(distractors),
        };
        let fits = task_fits(&states, &truth);
        assert_eq!(fits.len(), 2);
        assert!((fits[0].position_r2 - 1.0).abs() < 1e-9, "{fits:?}");
        assert!((fits[1].distractor_r2[0] - 1.0).abs() < 1e-9, "{fits:?}");
        assert!(fits[1].position_r2 < 0.5, "{fits:?}");
        assert_eq!(min_position_r2(&fits), fits[1].position_r2);
        assert!(fits[0].position_knn_r2 > 0.9, "{fits:?}");
        assert!(mean_position_r2(&fits) > min_position_r2(&fits));
    }
}

#[cfg(test)]
mod knn_tests {
    use super::*;
    use ndarray::{Array1, Array2};

    /// States on a circle, positions a nonlinear (squared) function of the angle: an affine map
    /// from the states cannot give them, neighbours can.
    #[test]
    fn neighbours_find_a_position_that_no_affine_map_gives() {
        let n = 400;
        let angle = |r: usize| r as f64 * std::f64::consts::TAU / n as f64;
        let states =
            Array2::from_shape_fn((n, 2), |(r, j)| if j == 0 { angle(r).cos() as f32 } else { angle(r).sin() as f32 });
        let positions = Array2::from_shape_fn((n, 2), |(r, j)| ((angle(r) + j as f64).sin().powi(2)) as f32);
        let truth = GroundTruthArrays {
            positions: Some(positions),
            tasks: Some(Array1::zeros(n)),
            progress: None,
            distractors: None,
        };
        let fit = &task_fits(&states, &truth)[0];
        assert!(fit.position_r2 < 0.1, "{fit:?}");
        assert!(fit.position_knn_r2 > 0.99, "{fit:?}");
    }
}

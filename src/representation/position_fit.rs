//! How well a representation's states give where the cars are, judged per task: the R² of the
//! best affine map from the states to the controlled car's true position, and the same for
//! each uncontrolled car (a distractor score). A mean over tasks can hide a task whose state
//! tracks the wrong car, so every figure and claim built on these also reports the minimum.

use faer::prelude::SolveLstsq;
use ndarray::{Array2, ArrayView2};
use serde::Serialize;

use crate::dataset::GroundTruthArrays;

/// The affine fits of one task's rows: what an experiment records of every stage's encoder.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AffineFit {
    pub task: usize,
    pub rows: usize,
    /// R² of the controlled car's (x, y) from the states (mean over x and y; 1: the states are
    /// an affine image of where the car is). NaN with too few rows to fit.
    pub position_r2: f64,
    /// The same for each uncontrolled car, in car order (empty where the data do not say
    /// where they are).
    pub distractor_r2: Vec<f64>,
}

impl AffineFit {
    /// The largest distractor R² (NaN without distractors).
    pub fn worst_distractor(&self) -> f64 {
        self.distractor_r2.iter().copied().fold(f64::NAN, f64::max)
    }
}

/// Every fit of one task's rows: the affine ones and the scores of nearest neighbours and
/// correlations, which cost the most.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskFit {
    #[serde(flatten)]
    pub affine: AffineFit,
    /// R² of the controlled car's position predicted from the states' nearest neighbours
    /// (the mean position of the k = 10 nearest other rows of the task, on up to 2 000 evenly
    /// spaced rows): whether the states hold the position at all, affinely or not. The RL
    /// stage reads states through nearest neighbours too.
    pub position_knn_r2: f64,
    /// srl-zoo's KNN-MSE: the mean squared Euclidean distance between a row's true position
    /// and those of its k = 5 nearest other rows of the task in state space (on the rows of
    /// `position_knn_r2`; srl-zoo draws a random sample instead). Lower is better; in the
    /// square of the positions' unit. NaN with too few rows.
    pub knn_mse: f64,
    /// srl-zoo's ground-truth correlation (GTC): per column of the true position, the largest
    /// absolute Pearson correlation with any state dimension over the task's rows (a constant
    /// state dimension correlates with nothing). NaN for a constant column.
    pub gtc: Vec<f64>,
    /// The mean of `gtc` over its defined entries (NaN if none is).
    pub gtc_mean: f64,
}

/// The rows of each task of the ground truth, in task order, with its true positions; None
/// without true tasks and positions.
fn rows_per_task(truth: &GroundTruthArrays) -> Option<(Vec<Vec<usize>>, &Array2<f32>)> {
    let (Some(tasks), Some(positions)) = (&truth.tasks, &truth.positions) else { return None };
    let n_tasks = tasks.iter().copied().max().map_or(0, |m| m.max(-1) + 1) as usize;
    let rows = (0..n_tasks).map(|task| (0..tasks.len()).filter(|&r| tasks[r] == task as i64).collect()).collect();
    Some((rows, positions))
}

/// One [`AffineFit`] per task of the ground truth, in task order; none without true tasks and
/// positions.
pub fn affine_fits(states: &Array2<f32>, truth: &GroundTruthArrays) -> Vec<AffineFit> {
    let Some((rows_per_task, positions)) = rows_per_task(truth) else { return Vec::new() };
    rows_per_task.iter().enumerate().map(|(task, rows)| affine_fit(states, truth, positions, task, rows)).collect()
}

/// One [`TaskFit`] per task of the ground truth, in task order; none without true tasks and
/// positions.
pub fn task_fits(states: &Array2<f32>, truth: &GroundTruthArrays) -> Vec<TaskFit> {
    let Some((rows_per_task, positions)) = rows_per_task(truth) else { return Vec::new() };
    let fit = |(task, rows): (usize, &Vec<usize>)| {
        let neighbours = Neighbours::of(states, rows, KNN_K);
        let gtc = ground_truth_correlation(states, rows, positions.view());
        TaskFit {
            affine: affine_fit(states, truth, positions, task, rows),
            position_knn_r2: neighbours.as_ref().map_or(f64::NAN, |n| n.r2(positions.view())),
            knn_mse: neighbours.as_ref().map_or(f64::NAN, |n| n.mse(positions.view(), SRL_ZOO_K)),
            gtc_mean: mean_of_defined(&gtc),
            gtc,
        }
    };
    rows_per_task.iter().enumerate().map(fit).collect()
}

/// The affine fits of task `task`'s `rows`.
fn affine_fit(
    states: &Array2<f32>,
    truth: &GroundTruthArrays,
    positions: &Array2<f32>,
    task: usize,
    rows: &[usize],
) -> AffineFit {
    let distractor_r2 = match &truth.distractors {
        Some(d) => (0..d.ncols() / 2)
            .map(|car| affine_r2(states.view(), rows, d.slice(ndarray::s![.., 2 * car..2 * car + 2])))
            .collect(),
        None => Vec::new(),
    };
    AffineFit { task, rows: rows.len(), position_r2: affine_r2(states.view(), rows, positions.view()), distractor_r2 }
}

/// The smallest position R² over tasks (NaN if any task could not be fitted, or none exist).
pub fn min_position_r2<'a>(fits: impl IntoIterator<Item = &'a AffineFit>) -> f64 {
    let r2: Vec<f64> = fits.into_iter().map(|f| f.position_r2).collect();
    if r2.is_empty() || r2.iter().any(|r| r.is_nan()) {
        return f64::NAN;
    }
    r2.into_iter().fold(f64::INFINITY, f64::min)
}

/// The mean position R² over tasks.
pub fn mean_position_r2<'a>(fits: impl IntoIterator<Item = &'a AffineFit>) -> f64 {
    let r2: Vec<f64> = fits.into_iter().map(|f| f.position_r2).collect();
    r2.iter().sum::<f64>() / r2.len() as f64
}

/// Mean over the columns of `targets` of the R² of a least-squares affine fit from the
/// `states` (any inputs) of `rows`; NaN with no more rows than parameters.
pub(super) fn affine_r2(states: ArrayView2<f32>, rows: &[usize], targets: ArrayView2<f32>) -> f64 {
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

/// Neighbours that predict a row in [`Neighbours::r2`], srl-zoo's in [`Neighbours::mse`],
/// and the most rows either judges.
const KNN_K: usize = 10;
const SRL_ZOO_K: usize = 5;
const KNN_ROWS: usize = 2000;
// srl-zoo's neighbours are the first of the ones searched for.
const _: () = assert!(SRL_ZOO_K <= KNN_K);

/// The k nearest other rows of a task in state space, nearest first, of up to [`KNN_ROWS`]
/// evenly spaced rows of it.
struct Neighbours {
    judged: Vec<usize>,
    nearest: Vec<Vec<usize>>,
}

impl Neighbours {
    /// None with no more rows than `k`.
    fn of(states: &Array2<f32>, rows: &[usize], k: usize) -> Option<Neighbours> {
        if rows.len() <= k {
            return None;
        }
        let n_judged = rows.len().min(KNN_ROWS);
        let judged: Vec<usize> = (0..n_judged).map(|i| rows[i * rows.len() / n_judged]).collect();
        let nearest = judged
            .iter()
            .map(|&r| {
                let mut near: Vec<(f32, usize)> = rows
                    .iter()
                    .filter(|&&o| o != r)
                    .map(|&o| (states.row(o).iter().zip(states.row(r)).map(|(a, b)| (a - b) * (a - b)).sum(), o))
                    .collect();
                near.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0));
                near.truncate(k);
                near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                near.into_iter().map(|(_, o)| o).collect()
            })
            .collect();
        Some(Neighbours { judged, nearest })
    }

    /// Mean over the columns of `targets` of the R² of predicting each judged row by the mean
    /// target of its nearest rows.
    fn r2(&self, targets: ArrayView2<f32>) -> f64 {
        let predict = |i: usize, j: usize| {
            let near = &self.nearest[i];
            near.iter().map(|&o| targets[[o, j]] as f64).sum::<f64>() / near.len() as f64
        };
        mean_r2(self.judged.len(), targets.ncols(), |i, j| targets[[self.judged[i], j]] as f64, predict)
    }

    /// srl-zoo's KNN-MSE with its `k` nearest rows: the mean over judged rows and their
    /// neighbours of the squared Euclidean distance between their targets.
    fn mse(&self, targets: ArrayView2<f32>, k: usize) -> f64 {
        let squared = |a: usize, b: usize| {
            targets.row(a).iter().zip(targets.row(b)).map(|(x, y)| (*x as f64 - *y as f64).powi(2)).sum::<f64>()
        };
        let total: f64 = self
            .judged
            .iter()
            .zip(&self.nearest)
            .flat_map(|(&r, near)| near[..k].iter().map(move |&o| squared(r, o)))
            .sum();
        total / (self.judged.len() * k) as f64
    }
}

/// srl-zoo's GTC on `rows`: per column of `targets`, the largest |Pearson r| with a column of
/// `states`. srl-zoo's own code takes the maximum over the whole correlation row, so with
/// several true columns it can also pick another true column; this takes state columns only.
fn ground_truth_correlation(states: &Array2<f32>, rows: &[usize], targets: ArrayView2<f32>) -> Vec<f64> {
    let centred = |column: &dyn Fn(usize) -> f64| {
        let values: Vec<f64> = rows.iter().map(|&r| column(r)).collect();
        let mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
        let deviations: Vec<f64> = values.iter().map(|v| v - mean).collect();
        let norm = deviations.iter().map(|d| d * d).sum::<f64>().sqrt();
        (deviations, norm)
    };
    let state_columns: Vec<(Vec<f64>, f64)> =
        (0..states.ncols()).map(|j| centred(&|r| states[[r, j]] as f64)).filter(|(_, norm)| *norm > 0.0).collect();
    (0..targets.ncols())
        .map(|j| {
            let (truth, truth_norm) = centred(&|r| targets[[r, j]] as f64);
            if truth_norm == 0.0 {
                return f64::NAN;
            }
            let correlation = |(s, norm): &(Vec<f64>, f64)| {
                (truth.iter().zip(s).map(|(a, b)| a * b).sum::<f64>() / (truth_norm * norm)).abs()
            };
            state_columns.iter().map(correlation).fold(0.0, f64::max)
        })
        .collect()
}

/// The mean of the entries that are not NaN; NaN if none is.
fn mean_of_defined(values: &[f64]) -> f64 {
    let defined: Vec<f64> = values.iter().copied().filter(|v| !v.is_nan()).collect();
    if defined.is_empty() {
        f64::NAN
    } else {
        defined.iter().sum::<f64>() / defined.len() as f64
    }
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
        let all = task_fits(&states, &truth);
        let fits = affine_fits(&states, &truth);
        assert_eq!(fits, all.iter().map(|f| f.affine.clone()).collect::<Vec<_>>());
        assert_eq!(fits.len(), 2);
        assert!((fits[0].position_r2 - 1.0).abs() < 1e-9, "{fits:?}");
        assert!((fits[1].distractor_r2[0] - 1.0).abs() < 1e-9, "{fits:?}");
        assert!(fits[1].position_r2 < 0.5, "{fits:?}");
        assert_eq!(min_position_r2(&fits), fits[1].position_r2);
        assert!(all[0].position_knn_r2 > 0.9, "{all:?}");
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
        assert!(fit.affine.position_r2 < 0.1, "{fit:?}");
        assert!(fit.position_knn_r2 > 0.99, "{fit:?}");
    }
}

#[cfg(test)]
mod srl_zoo_tests {
    use super::*;
    use ndarray::array;

    /// States 0, 1, 3, 7 on a line; with k = 2 the neighbours are {1, 2}, {0, 2}, {1, 0} and
    /// {2, 1}, whose squared position distances sum to 9 + 6 + 5 + 59 = 79 over 8 pairs.
    #[test]
    fn knn_mse_is_the_mean_squared_distance_to_the_neighbours_true_positions() {
        let states = array![[0.0f32], [1.0], [3.0], [7.0]];
        let positions = array![[0.0f32, 0.0], [2.0, 1.0], [2.0, 0.0], [5.0, 5.0]];
        let neighbours = Neighbours::of(&states, &[0, 1, 2, 3], 2).unwrap();
        assert_eq!(neighbours.nearest, vec![vec![1, 2], vec![0, 2], vec![1, 0], vec![2, 1]]);
        assert_eq!(neighbours.mse(positions.view(), 2), 79.0 / 8.0);
        // k = 1: 5 + 5 + 1 + 34 over 4 rows.
        assert_eq!(neighbours.mse(positions.view(), 1), 45.0 / 4.0);
        assert!(Neighbours::of(&states, &[0, 1], 2).is_none());
    }

    /// x = 1, 2, 3, 4 and y = 1, 0, 0, 1 against states s0 = 1, 3, 2, 4 (r(x, s0) = 4/5,
    /// r(y, s0) = 0), s1 = 2, 0, 1, 1 (r(x, s1) = −1/√10, r(y, s1) = 1/√2) and a constant s2.
    #[test]
    fn gtc_takes_each_true_column_s_largest_absolute_correlation_with_a_state() {
        let states = array![[1.0f32, 2.0, 5.0], [3.0, 0.0, 5.0], [2.0, 1.0, 5.0], [4.0, 1.0, 5.0]];
        let truth = array![[1.0f32, 1.0], [2.0, 0.0], [3.0, 0.0], [4.0, 1.0]];
        let gtc = ground_truth_correlation(&states, &[0, 1, 2, 3], truth.view());
        assert!((gtc[0] - 0.8).abs() < 1e-12, "{gtc:?}");
        assert!((gtc[1] - 0.5f64.sqrt()).abs() < 1e-12, "{gtc:?}");
        assert!((mean_of_defined(&gtc) - (0.8 + 0.5f64.sqrt()) / 2.0).abs() < 1e-12);
        // Rows 1 and 2 only: y is constant there, x correlates fully with s0 and s1.
        let two = ground_truth_correlation(&states, &[1, 2], truth.view());
        assert!((two[0] - 1.0).abs() < 1e-12 && two[1].is_nan(), "{two:?}");
        assert_eq!(mean_of_defined(&two), two[0]);
    }
}

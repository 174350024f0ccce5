//! Whether an encoder's states have collapsed: the spread of each gate's states on the data
//! against the spread of the normalised input, and the warning `mtlrp train` prints after
//! training when a prior had nothing to learn from (constant rewards, say).

use std::fmt;

use ndarray::ArrayView2;

use super::learned::argmax_rows;
use crate::dataset::check::REMEDY;
use crate::progress::count;
use mtlrp_model::Encoder;

/// States whose spread is below this share of the input's are called collapsed. A healthy
/// encoder of the slot-car data spreads its states about as widely as its normalised input
/// (ratio 1–1.5); one trained on constant rewards shrank them to 3·10⁻⁴.
pub const COLLAPSE_RATIO: f64 = 0.01;

/// The spread (√ of the summed variances over the dimensions) of states and input.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpread {
    /// Of the input as the encoder sees it: mean subtracted per pixel, divided by its global
    /// standard deviation, over the pixels' mean variance (1 on its own training data).
    pub input: f64,
    /// Per gate in use, in gate order: (gate, rows whose most active gate it is, the spread
    /// of the states of those rows).
    pub per_gate: Vec<(usize, usize, f64)>,
}

impl StateSpread {
    /// The spread of `encoder`'s states of the rows of `observations` [n, N].
    pub fn of(encoder: &Encoder, observations: ArrayView2<f32>) -> Self {
        let pixels = observations.as_standard_layout();
        let (states, gates) = encoder.encode(pixels.as_slice().expect("standard layout"), 1024);
        let n = observations.nrows();
        let states = ndarray::Array2::from_shape_vec((n, encoder.state_dim()), states).expect("M values per row");
        let gates = ndarray::Array2::from_shape_vec((n, encoder.n_gates()), gates).expect("T values per row");
        let most_active = argmax_rows(&gates);
        let per_gate = (0..encoder.n_gates())
            .filter_map(|g| {
                let rows: Vec<usize> = (0..n).filter(|&r| most_active[r] == g).collect();
                (!rows.is_empty()).then(|| (g, rows.len(), spread(states.view(), &rows)))
            })
            .collect();
        let all: Vec<usize> = (0..n).collect();
        let input_std = spread(observations, &all) / (observations.ncols() as f64).sqrt();
        let global_std = f64::from(encoder.normalization.stats().std);
        StateSpread { input: input_std / global_std, per_gate }
    }

    /// One warning per gate whose states have collapsed.
    pub fn warnings(&self) -> Vec<String> {
        self.per_gate
            .iter()
            .filter(|(_, _, s)| *s < COLLAPSE_RATIO * self.input)
            .map(|&(g, rows, s)| {
                format!(
                    "the states of gate {g} ({}) have collapsed: their spread is {s:.1e}, against {:.2} of the \
                     normalised input, so they hardly change with the observation; the priors had little to learn \
                     from (see the data check above; {REMEDY})",
                    count(rows, "row"),
                    self.input
                )
            })
            .collect()
    }
}

impl fmt::Display for StateSpread {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let gates: Vec<String> = self
            .per_gate
            .iter()
            .map(|&(g, rows, s)| format!("gate {g} {} ({})", short(s), count(rows, "row")))
            .collect();
        write!(f, "spread of the states: {} (of the normalised input: {:.3})", gates.join(", "), self.input)
    }
}

/// Three decimals, or three significant digits where those would read 0.000.
fn short(x: f64) -> String {
    if x.abs() < 1e-3 && x != 0.0 {
        format!("{x:.2e}")
    } else {
        format!("{x:.3}")
    }
}

/// √(Σ_j var_j) over the columns j of `values`, on `rows` (population variance, in f64).
fn spread(values: ArrayView2<f32>, rows: &[usize]) -> f64 {
    let d = values.ncols();
    let (mut sum, mut squares) = (vec![0.0f64; d], vec![0.0f64; d]);
    for &r in rows {
        for (j, &v) in values.row(r).iter().enumerate() {
            sum[j] += f64::from(v);
            squares[j] += f64::from(v) * f64::from(v);
        }
    }
    let n = rows.len().max(1) as f64;
    let variance: f64 = sum.iter().zip(&squares).map(|(s, q)| (q / n - (s / n).powi(2)).max(0.0)).sum();
    variance.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn spread_is_the_root_of_the_summed_variances_worked_by_hand() {
        // Column 0 on rows 0 and 2: 1 and 3, variance 1; column 1: 0 and 4, variance 4.
        let v = array![[1.0f32, 0.0], [9.0, 9.0], [3.0, 4.0]];
        assert!((spread(v.view(), &[0, 2]) - 5f64.sqrt()).abs() < 1e-12);
        assert_eq!(spread(v.view(), &[1]), 0.0);
    }

    #[test]
    fn only_gates_far_below_the_input_are_called_collapsed() {
        let s = StateSpread { input: 1.0, per_gate: vec![(0, 10, 3e-4), (2, 5, 0.5)] };
        let w = s.warnings();
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].starts_with("the states of gate 0 (10 rows) have collapsed: their spread is 3.0e-4"), "{}", w[0]);
        assert_eq!(
            s.to_string(),
            "spread of the states: gate 0 3.00e-4 (10 rows), gate 2 0.500 (5 rows) (of the normalised input: 1.000)"
        );
    }
}

use mtlrp_model::gate_metrics;

#[test]
fn pure_confident_gates() {
    // Two tasks, each on its own gate, χ one-hot.
    let gates = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0];
    let m = gate_metrics(&gates, 3, &[0, 0, 1, 1]);
    assert_eq!((m.purity, m.gates_used), (1.0, 2));
    assert!(m.mean_entropy.abs() < 1e-12);
    assert!((m.nmi - 1.0).abs() < 1e-12);
}

#[test]
fn one_gate_for_two_tasks() {
    let gates = [0.5f32, 0.5, 0.5, 0.5, 0.6, 0.4, 0.6, 0.4];
    let m = gate_metrics(&gates, 2, &[0, 0, 1, 1]);
    assert_eq!((m.purity, m.gates_used, m.nmi), (0.5, 1, 0.0));
    let h = |p: f64| -(p * p.ln() + (1.0 - p) * (1.0 - p).ln());
    assert!((m.mean_entropy - (h(0.5) + h(0.6)) / 2.0).abs() < 1e-6);
}

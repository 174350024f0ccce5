//! `mtlrp export`: numpy alone, following the file's own description, computes from the
//! safetensors file the states that `mtlrp encode` gives.

use crate::common::{fixture, load_config, mtlrp_ok, random_data};

#[test]
fn numpy_reproduces_the_states_of_an_exported_encoder() {
    let cfg = load_config("two-cars-static.toml");
    let data = random_data(&cfg.env, 1.0, 2, 1);
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    data.write_npz(&dir.path().join("d.npz")).unwrap();
    for (name, method, phi_pre) in [("identity", "mtlrp", "[]"), ("mlp", "mtlrp", "[12, 6]"), ("lrp", "lrp", "[]")] {
        std::fs::write(dir.path().join("c.toml"), format!("[model]\nphi_pre = {phi_pre}\n")).unwrap();
        let ckpt = path(name);
        let (config, data) = (path("c.toml"), path("d.npz"));
        mtlrp_ok(&["train", "--config", &config, "--method", method, "--data", &data, "--out", &ckpt, "--epochs", "2"]);
        mtlrp_ok(&["export", "--encoder", &ckpt]);
        mtlrp_ok(&["encode", "--encoder", &ckpt, "--data", &path("d.npz"), "--out", &path("states.npz")]);
        let script = fixture("safetensors_forward.py");
        let weights = format!("{ckpt}/encoder.safetensors");
        let run = std::process::Command::new("python3")
            .arg(&script)
            .args([&weights, &path("d.npz"), &path("numpy.npy")])
            .output()
            .expect("python3 runs");
        assert!(run.status.success(), "{name}: {}", String::from_utf8_lossy(&run.stderr));
        let ours: ndarray::Array2<f32> = ndarray_npy::NpzReader::new(std::fs::File::open(path("states.npz")).unwrap())
            .unwrap()
            .by_name("states")
            .unwrap();
        let theirs: ndarray::Array2<f64> = ndarray_npy::read_npy(path("numpy.npy")).unwrap();
        assert_eq!(ours.dim(), theirs.dim(), "{name}");
        let scale = theirs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let max_diff = ours.iter().zip(&theirs).map(|(a, b)| (*a as f64 - b).abs()).fold(0.0, f64::max);
        assert!(scale > 0.0 && max_diff <= 1e-4 * scale, "{name}: max difference {max_diff} (scale {scale})");
    }
}

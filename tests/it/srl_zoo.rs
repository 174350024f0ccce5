//! `mtlrp convert --srl-zoo`: srl-zoo dataset folders, written by numpy as the S-RL Toolbox
//! writes them, against rows worked out by hand.

use std::path::Path;

use crate::common::{copy_dir, mtlrp};
use mtlrp::dataset::Dataset;

/// The frame of row r: one flat colour, which area averaging keeps and JPEG nearly keeps.
fn colour(r: usize) -> [u8; 3] {
    [(r * 40) as u8, (255 - r * 40) as u8, 100]
}

/// `root/NAME/`: two episodes (rows 0–2 and 3–4) of 8 × 8 JPEG frames, and srl-zoo's two
/// `.npz` files written by numpy, `images_path` as a numpy str array without `.jpg`.
fn write_srl_zoo(root: &Path, name: &str) {
    let dir = root.join(name);
    for r in 0..5 {
        let (record, frame) = if r < 3 { (0, r) } else { (1, r - 3) };
        let folder = dir.join(format!("record_{record:03}"));
        std::fs::create_dir_all(&folder).unwrap();
        let image = image::RgbImage::from_pixel(8, 8, image::Rgb(colour(r)));
        image.save(folder.join(format!("frame{frame:06}.jpg"))).unwrap();
    }
    let script = "import numpy as np, sys\n\
        d, name = sys.argv[1], sys.argv[2]\n\
        np.savez(d + '/preprocessed_data.npz', episode_starts=np.array([True, False, False, True, False]),\n\
                 actions=np.array([0, 1, 2, 1, 0]), rewards=np.array([1.0, 3.0, 5.0, -1.0, 2.0]))\n\
        paths = [f'{name}/record_000/frame{i:06d}' for i in range(3)] + [f'{name}/record_001/frame{i:06d}' for i in range(2)]\n\
        np.savez(d + '/ground_truth.npz', images_path=np.array(paths),\n\
                 ground_truth_states=np.arange(5.0)[:, None] * [1.0, 2.0, 3.0], target_positions=np.zeros((2, 3)))\n";
    let made = std::process::Command::new("python3").args(["-c", script]).arg(&dir).arg(name).output().unwrap();
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
}

fn convert(dirs: &[&Path], out: &Path) -> assert_cmd::assert::Assert {
    let mut cmd = mtlrp();
    cmd.arg("convert").args(["--size", "2", "--out"]).arg(out);
    for d in dirs {
        cmd.arg("--srl-zoo").arg(d);
    }
    cmd.assert()
}

/// Rewards move down one row within each episode (the toolbox's rewards[t] follows
/// actions[t]; mtlrp's rewards[t + 1] does), so each episode's last reward is dropped; the
/// true states become `positions`, and folder i is task i.
#[test]
fn an_srl_zoo_folder_converts_to_the_rows_worked_out_by_hand() {
    let root = tempfile::tempdir().unwrap();
    write_srl_zoo(root.path(), "toy");
    let out = root.path().join("toy.npz");
    let said = convert(&[&root.path().join("toy")], &out).success().get_output().stdout.clone();
    assert!(String::from_utf8_lossy(&said).contains("5 rows in 2 episodes of 1 task(s)"), "{said:?}");
    let d = Dataset::read_npz(&out).unwrap();
    assert_eq!(d.rewards.to_vec(), vec![0.0, 1.0, 3.0, 0.0, -1.0]);
    assert_eq!(d.actions.to_vec(), vec![0, 1, 2, 1, 0]);
    assert_eq!(d.episode_starts.to_vec(), vec![true, false, false, true, false]);
    assert_eq!(d.tasks().unwrap().to_vec(), vec![0; 5]);
    let positions = d.positions().unwrap();
    assert_eq!(positions.shape(), [5, 3]);
    assert_eq!(positions.row(4).to_vec(), vec![4.0, 8.0, 12.0]);
    assert_eq!(d.observations.ncols(), 2 * 2 * 3);
    for r in 0..5 {
        for (i, &v) in d.observations.row(r).iter().enumerate() {
            let expected = f32::from(colour(r)[i % 3]) / 255.0;
            assert!((v - expected).abs() <= 3.0 / 255.0, "row {r} value {i}: {v} against {expected}");
        }
    }

    // Two folders are two tasks; a renamed folder is found through the rest of its paths.
    copy_dir(&root.path().join("toy"), &root.path().join("renamed"));
    let both = root.path().join("both.npz");
    convert(&[&root.path().join("toy"), &root.path().join("renamed")], &both).success();
    let d2 = Dataset::read_npz(&both).unwrap();
    assert_eq!(d2.tasks().unwrap().to_vec(), [vec![0; 5], vec![1; 5]].concat());
    assert_eq!(d2.observations.slice(ndarray::s![5.., ..]), d.observations);
    assert_eq!(d2.n_episodes(), 4);

    // A one-dimensional true state (older files' `arm_states`) is one column.
    let script = "import numpy as np, sys\n\
        paths = [f'toy/record_000/frame{i:06d}' for i in range(3)] + [f'toy/record_001/frame{i:06d}' for i in range(2)]\n\
        np.savez(sys.argv[1] + '/ground_truth.npz', images_path=np.array(paths), arm_states=np.arange(5.0) * 2)\n";
    let made =
        std::process::Command::new("python3").args(["-c", script]).arg(root.path().join("toy")).output().unwrap();
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let one_d = root.path().join("one-d.npz");
    convert(&[&root.path().join("toy")], &one_d).success();
    let positions = Dataset::read_npz(&one_d).unwrap().positions().unwrap().to_owned();
    assert_eq!(positions.shape(), [5, 1]);
    assert_eq!(positions.column(0).to_vec(), vec![0.0, 2.0, 4.0, 6.0, 8.0]);
}

#[test]
fn a_missing_frame_or_array_is_named_and_nothing_is_written() {
    let root = tempfile::tempdir().unwrap();
    write_srl_zoo(root.path(), "toy");
    let dir = root.path().join("toy");
    let out = root.path().join("out.npz");
    std::fs::remove_file(dir.join("record_001/frame000001.jpg")).unwrap();
    let stderr = convert(&[&dir], &out).code(2).get_output().stderr.clone();
    let stderr = String::from_utf8_lossy(&stderr);
    assert!(stderr.contains("ground_truth.npz") && stderr.contains("images_path"), "{stderr}");
    assert!(stderr.contains("row 4") && stderr.contains("frame000001.jpg"), "{stderr}");
    assert!(!out.exists());

    // images_path of numbers, and one row short: each named with its file.
    let script = "import numpy as np, sys\n\
        np.savez(sys.argv[1] + '/ground_truth.npz', images_path=np.arange(5))\n";
    let made = std::process::Command::new("python3").args(["-c", script]).arg(&dir).output().unwrap();
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let stderr = convert(&[&dir], &out).code(2).get_output().stderr.clone();
    let stderr = String::from_utf8_lossy(&stderr);
    assert!(stderr.contains("images_path") && stderr.contains("expected a numpy str or bytes array"), "{stderr}");
    let script = "import numpy as np, sys\n\
        np.savez(sys.argv[1] + '/ground_truth.npz', images_path=np.array(['toy/record_000/frame000000'] * 4))\n";
    let made = std::process::Command::new("python3").args(["-c", script]).arg(&dir).output().unwrap();
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let stderr = convert(&[&dir], &out).code(2).get_output().stderr.clone();
    let stderr = String::from_utf8_lossy(&stderr);
    assert!(stderr.contains("has 4 rows but `episode_starts` has 5"), "{stderr}");
    assert!(!out.exists());

    std::fs::remove_file(dir.join("preprocessed_data.npz")).unwrap();
    let stderr = convert(&[&dir], &out).failure().get_output().stderr.clone();
    assert!(String::from_utf8_lossy(&stderr).contains("preprocessed_data.npz"), "{stderr:?}");
    assert!(!out.exists());
}

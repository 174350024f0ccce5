//! `cargo bench -p mtlrp-model`: median seconds per MT-LRP / LRP training epoch on ndarray.

use mtlrp_model::bench::bench_epoch;
use mtlrp_model::{ndarray_device, EncoderConfig, GatedConfig, LrpConfig};

fn main() {
    let epochs = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(12);
    let only = std::env::args().skip(1).find(|a| !a.starts_with('-') && a.parse::<usize>().is_err());
    let device = ndarray_device();
    for (name, config) in [
        ("MT-LRP T=5 M=2", EncoderConfig::Gated(GatedConfig::new())),
        ("LRP M=4", EncoderConfig::Lrp(LrpConfig::new())),
    ] {
        if only.as_deref().is_some_and(|o| !name.starts_with(o)) {
            continue;
        }
        let r = bench_epoch(&config, epochs, &device);
        println!(
            "{name}: median {:.4} s/epoch, min {:.4} s ({} steps/epoch, {epochs} epochs)",
            r.median_seconds, r.min_seconds, r.steps_per_epoch
        );
    }
}

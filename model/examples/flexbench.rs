// TEMPORARY: seconds per MT-LRP epoch on the flex backend (cargo run --release --features flex).
fn main() {
    #[cfg(feature = "flex")]
    {
        let epochs = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(12);
        let cfg = mtlrp_model::EncoderConfig::Gated(mtlrp_model::GatedConfig::new());
        let r = mtlrp_model::bench::bench_epoch(&cfg, epochs, &burn::tensor::Device::flex());
        println!("flex MT-LRP: median {:.4} s/epoch, min {:.4}", r.median_seconds, r.min_seconds);
    }
}

// TEMPORARY: prints a training history at full precision, to compare before/after changes.
use mtlrp_model::bench::SyntheticData;
use mtlrp_model::*;

fn main() {
    let data = SyntheticData::new(20, 100, 768, 3);
    for cfg in [EncoderConfig::Gated(GatedConfig::new()), EncoderConfig::Lrp(LrpConfig::new())] {
        let tc = TrainConfig::new().with_epochs(4).with_seed(1);
        let t = train_new(&cfg, &data.transitions(), &LossConfig::new(), &tc, &ndarray_device(), &mut Silent).unwrap();
        for r in &t.history {
            println!("{:?}", r.train.as_array());
            println!("{:?}", r.validation.unwrap().as_array());
        }
        let (s, g) = t.encoder.encode(&data.observations[..768 * 5], 100);
        println!("{s:?}\n{g:?}");
    }
}

//! The `mtlrp` binary: the command line of [`cli`] over the `mtlrp` library.

mod cli;

fn main() -> std::process::ExitCode {
    single_threaded_gemm();
    cli::main()
}

/// Lets matrixmultiply (burn-ndarray's matmul) run each product on one thread unless the user
/// chose otherwise. burn-ndarray already spreads batched products and the experiment spreads
/// repetitions over rayon's workers; matrixmultiply's own threads on top of them compete for
/// the same cores. Measured on 2 cores (model/PERFORMANCE.md, "One thread per matmul"): one
/// encoder's epoch 0.079–0.086 s against 0.099–0.109 s, a population of 8 ~10 % faster.
/// Set here, before any thread starts and before matrixmultiply reads it once.
fn single_threaded_gemm() {
    if std::env::var_os("MATMUL_NUM_THREADS").is_none() {
        std::env::set_var("MATMUL_NUM_THREADS", "1");
    }
}

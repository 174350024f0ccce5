//! The `mtlrp` binary: the command line of [`cli`] over the `mtlrp` library.

mod cli;

fn main() -> std::process::ExitCode {
    single_threaded_gemm();
    retain_freed_memory();
    quiet_vulkan_loader();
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

/// Keeps freed memory in the process instead of handing it back to the kernel. A training step
/// allocates and frees tensors of hundreds of kB (a population's pair matrices, a batch of
/// 2B × 768 inputs, the first layer's gradient), and glibc serves many of them from fresh
/// `mmap`ed pages: each page faults in on first touch, and each `munmap` interrupts the other
/// core to flush its TLB. With a fixed 32 MiB threshold (the largest glibc accepts) and
/// trimming only past 512 MiB free, they come from the heap again. Measured on 2 cores
/// (model/PERFORMANCE.md, "Freed memory stays in the process"): a third fewer page faults,
/// a population of 8 up to 10 % faster in `mtlrp bench train`, a stage of the protocol as fast
/// as before; the results are the same bits, since only where memory comes from changes. Set
/// before any thread allocates.
fn retain_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets two of glibc's allocator parameters; it is called before any
    // other thread exists, and a refused value (return 0) leaves glibc's default in place.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 512 << 20);
    }
}

/// Gives the Vulkan loader an empty private runtime folder where the session has none (a
/// cluster job, CI, ssh without a login session): it looks there for a Wayland display and,
/// without XDG_RUNTIME_DIR, prints "error: XDG_RUNTIME_DIR is invalid or not set" on every
/// successful wgpu run. Set before any thread starts, like the above.
fn quiet_vulkan_loader() {
    if !cfg!(feature = "wgpu") || std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    let user = std::env::var("USER").unwrap_or_default();
    let dir = std::env::temp_dir().join(format!("mtlrp-runtime-{user}"));
    #[cfg(unix)]
    let created = {
        use std::os::unix::fs::DirBuilderExt;
        std::fs::DirBuilder::new().mode(0o700).create(&dir).is_ok() || dir.is_dir()
    };
    #[cfg(not(unix))]
    let created = false;
    if created {
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}

//! Benchmarks of the stack's transport (`cargo run --release -p eddy-bench --bin ipc_hops`):
//! the processes of a [`Topology`] pass the real samples around a ring over a [`Link`], either
//! eddy-ipc (iceoryx2 shared memory) or a Unix-domain-socket baseline that sends the samples'
//! bytes, and the first process measures each lap from the samples' monotonic stamps.

pub mod link;
pub mod measure;
pub mod topology;

/// The `eddy` binary next to the running benchmark's executable (target/release/eddy).
pub fn eddy() -> anyhow::Result<std::path::PathBuf> {
    use anyhow::Context;
    let exe = std::env::current_exe()?;
    let path = exe.parent().context("no directory")?.join("eddy");
    if !path.exists() {
        anyhow::bail!("{} not found: build it first with `cargo build --release -p eddy-cli`", path.display());
    }
    Ok(path)
}

/// The median of `v` (the mean of the middle two for an even count); NaN for none.
pub fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

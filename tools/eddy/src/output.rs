//! Result files: the output directory with its `--force` rule, CSV with a fixed header, JSON.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::Context;

use crate::exit::Failure;

/// Makes `dir` ready for a run's results. A directory that already holds results (`marker`,
/// the file every run writes, is present) is refused unless `force` is given, in which case
/// its result files are overwritten. Missing directories are created.
pub fn prepare_dir(dir: &Path, marker: &str, force: bool) -> Result<(), Failure> {
    let existing = dir.join(marker);
    if existing.exists() && !force {
        return Err(Failure::output_dir(anyhow::anyhow!(
            "--out {}: already holds results ({} exists); pass --force to overwrite them",
            dir.display(),
            existing.display()
        )));
    }
    fs::create_dir_all(dir)
        .with_context(|| format!("--out {}: cannot create the output directory", dir.display()))
        .map_err(Failure::output_dir)
}

/// Writes `rows` under `header`, one line each, every value in Rust's shortest round-trip
/// form (`{}` of f64), so the file is deterministic and reads back bit for bit.
pub fn write_csv<const N: usize>(path: &Path, header: &[&str; N], rows: &[[f64; N]]) -> anyhow::Result<()> {
    let mut out = BufWriter::new(fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?);
    writeln!(out, "{}", header.join(","))?;
    for row in rows {
        let line: Vec<String> = row.iter().map(f64::to_string).collect();
        writeln!(out, "{}", line.join(","))?;
    }
    out.flush().with_context(|| format!("cannot write {}", path.display()))
}

/// Writes `value` as pretty-printed JSON, its fields in declaration order.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(value)?;
    fs::write(path, text + "\n").with_context(|| format!("cannot write {}", path.display()))
}

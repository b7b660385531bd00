//! Value parsers for numeric flags: clap calls them while it parses, so an out-of-range value
//! is a usage error (exit code 2) that names the flag and its allowed range, before anything runs.

/// A finite number (no range).
pub fn finite(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err("must be a finite number".into())
    }
}

/// A finite number in the closed range `lo ..= hi`, in `unit`.
pub fn within(
    lo: f64,
    hi: f64,
    unit: &'static str,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |s| {
        let v = finite(s)?;
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(format!("must be within {lo} … {hi} {unit}"))
        }
    }
}

/// A finite number greater than zero, in `unit`.
pub fn positive(unit: &'static str) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |s| {
        let v = finite(s)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(format!("must be greater than 0 {unit}"))
        }
    }
}

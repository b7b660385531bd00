//! HdrHistogram's percentile-distribution text format (`.hgrm`), as Java's
//! `AbstractHistogram.outputPercentileDistribution` writes it (5 ticks per half distance), so
//! HdrHistogram's plotting tools read the files. The `hdrhistogram` crate can iterate the
//! percentiles but has no writer for this format, hence this module.
//!
//! ```text
//!        Value     Percentile TotalCount 1/(1-Percentile)
//!
//!       12.287 0.000000000000          1           1.00
//!       ...
//!     1043.455 1.000000000000       1200
//! #[Mean    =       87.113, StdDeviation   =       46.052]
//! #[Max     =     1043.455, Total count    =         1200]
//! #[Buckets =           27, SubBuckets     =         2048]
//! ```

use std::fmt::Write;

use hdrhistogram::Histogram;

/// Percentile ticks per half distance to 100 %, as in Java's default.
const TICKS_PER_HALF_DISTANCE: u32 = 5;

/// One row of the distribution: `TotalCount` values are at most `value`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    pub value: f64,
    /// 0 to 1.
    pub percentile: f64,
    pub total_count: u64,
}

impl Row {
    /// The `1/(1-Percentile)` column: the x coordinate of percentile plots (infinite at 1).
    pub fn inverse(&self) -> f64 {
        1.0 / (1.0 - self.percentile)
    }
}

/// A parsed `.hgrm` file; values in the unit it was written in.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution {
    pub rows: Vec<Row>,
    pub mean: f64,
    pub std_deviation: f64,
    pub max: f64,
    pub total_count: u64,
    pub buckets: u64,
    pub sub_buckets: u64,
}

/// Why a `.hgrm` text could not be read.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum HgrmError {
    #[error("line {line}: {reason}")]
    Line { line: usize, reason: String },
    #[error("no {0} in the footer")]
    Missing(&'static str),
}

/// Writes `h` in the percentile-distribution format, every value divided by `unit_ratio`
/// (1000 for a histogram of ns written in µs).
pub fn write(h: &Histogram<u64>, unit_ratio: f64) -> String {
    let digits = usize::from(h.sigfig());
    let mut out = format!("{:>12} {:>14} {:>10} {:>14}\n\n", "Value", "Percentile", "TotalCount", "1/(1-Percentile)");
    let mut total = 0;
    for v in h.iter_quantiles(TICKS_PER_HALF_DISTANCE) {
        total += v.count_since_last_iteration();
        let (value, p) = (v.value_iterated_to() as f64 / unit_ratio, v.quantile_iterated_to());
        let _ = write!(out, "{value:>12.digits$} {p:>2.12} {total:>10}");
        let _ = if p < 1.0 { writeln!(out, " {:>14.2}", 1.0 / (1.0 - p)) } else { writeln!(out) };
    }
    let scaled = |x: f64| x / unit_ratio;
    let max = if h.is_empty() { 0.0 } else { scaled(h.max() as f64) };
    let sub_buckets = (2 * 10_u64.pow(h.sigfig().into())).next_power_of_two();
    let _ = writeln!(
        out,
        "#[Mean    = {:>12.digits$}, StdDeviation   = {:>12.digits$}]",
        scaled(h.mean()),
        scaled(h.stdev())
    );
    let _ = writeln!(out, "#[Max     = {max:>12.digits$}, Total count    = {:>12}]", h.len());
    let _ = writeln!(out, "#[Buckets = {:>12}, SubBuckets     = {sub_buckets:>12}]", h.buckets());
    out
}

/// Reads a percentile-distribution text (the header line, the rows, the `#[...]` footer).
pub fn parse(text: &str) -> Result<Distribution, HgrmError> {
    let mut rows = Vec::new();
    let mut footer = Vec::new();
    for (index, line) in text.lines().enumerate() {
        let line_error = |reason: String| HgrmError::Line { line: index + 1, reason };
        let trimmed = line.trim();
        if let Some(fields) = trimmed.strip_prefix("#[").and_then(|l| l.strip_suffix(']')) {
            for field in fields.split(',') {
                let (key, value) = field.split_once('=').ok_or_else(|| line_error(format!("no '=' in {field:?}")))?;
                footer.push((key.trim().to_owned(), value.trim().to_owned()));
            }
        } else if !trimmed.is_empty() && !trimmed.starts_with("Value") {
            rows.push(parse_row(trimmed).map_err(line_error)?);
        }
    }
    let get = |key: &'static str| {
        let (_, text) = footer.iter().find(|(k, _)| k == key).ok_or(HgrmError::Missing(key))?;
        Ok::<_, HgrmError>(text.as_str())
    };
    let number = |key| get(key)?.parse::<f64>().map_err(|_| HgrmError::Missing(key));
    let count = |key| get(key)?.parse::<u64>().map_err(|_| HgrmError::Missing(key));
    Ok(Distribution {
        rows,
        mean: number("Mean")?,
        std_deviation: number("StdDeviation")?,
        max: number("Max")?,
        total_count: count("Total count")?,
        buckets: count("Buckets")?,
        sub_buckets: count("SubBuckets")?,
    })
}

/// `Value Percentile TotalCount [1/(1-Percentile)]`; the last column is derived, so unread.
fn parse_row(line: &str) -> Result<Row, String> {
    let fields: Vec<&str> = line.split_whitespace().collect();
    let [value, percentile, total_count, ..] = fields[..] else {
        return Err(format!("expected 3 or 4 columns in {line:?}"));
    };
    let bad = |what: &str| format!("bad {what} in {line:?}");
    Ok(Row {
        value: value.parse().map_err(|_| bad("value"))?,
        percentile: percentile.parse().map_err(|_| bad("percentile"))?,
        total_count: total_count.parse().map_err(|_| bad("total count"))?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Histogram<u64> {
        let mut h = crate::recorder::histogram();
        for us in 1..=1000_u64 {
            h.record(us * 1_000 + 17).unwrap();
        }
        h.record(50_000_000).unwrap();
        h
    }

    #[test]
    fn matches_javas_layout() {
        let text = write(&sample(), 1e3);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "       Value     Percentile TotalCount 1/(1-Percentile)");
        assert_eq!(lines[1], "");
        assert_eq!(lines[2], "       1.023 0.000000000000          1           1.00");
        assert!(lines.iter().rev().nth(3).unwrap().ends_with(" 1.000000000000       1001"), "{text}");
        assert_eq!(lines[lines.len() - 2], "#[Max     =    50003.967, Total count    =         1001]");
        assert_eq!(lines[lines.len() - 1], "#[Buckets =           17, SubBuckets     =         2048]");
    }

    #[test]
    fn round_trips() {
        let h = sample();
        let d = parse(&write(&h, 1e3)).unwrap();
        assert_eq!(d.total_count, 1001);
        assert_eq!(d.max, h.max() as f64 / 1e3);
        assert_eq!((d.buckets, d.sub_buckets), (u64::from(h.buckets()), 2048));
        assert!((d.mean - h.mean() / 1e3).abs() < 1e-3);
        let last = d.rows.last().unwrap();
        assert_eq!((last.value, last.percentile, last.total_count), (d.max, 1.0, 1001));
        assert!(d.rows.windows(2).all(|w| w[0].percentile < w[1].percentile && w[0].value <= w[1].value));
    }

    #[test]
    fn empty_histogram_has_only_header_and_footer() {
        let d = parse(&write(&crate::recorder::histogram(), 1e3)).unwrap();
        assert!(d.rows.is_empty());
        assert_eq!((d.total_count, d.max), (0, 0.0));
    }

    #[test]
    fn broken_text_is_rejected() {
        assert_eq!(
            parse("  1.0 0.5\n"),
            Err(HgrmError::Line { line: 1, reason: "expected 3 or 4 columns in \"1.0 0.5\"".into() })
        );
        assert_eq!(parse("  1.0 0.5 1 2.0\n"), Err(HgrmError::Missing("Mean")));
    }
}

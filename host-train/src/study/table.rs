//! Writing the report's tables: CSV fields and numbers, a [`MeanCi`] as a cell, and a file put
//! in place atomically. Used by [`super::report`] and [`super::claims`].

use crate::stats::MeanCi;
use anyhow::Result;
use std::path::Path;

/// A CSV field: quoted (inner quotes doubled) when it holds a comma or a quote.
pub(super) fn csv_field(s: &str) -> String {
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A number in a CSV cell: six decimals, empty for NaN.
pub(super) fn csv_number(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        format!("{x:.6}")
    }
}

/// A mean and its interval in a markdown cell: `0.700 ± 0.248`, `0.700` for one value, `–`
/// for none.
pub(super) fn mean_ci_text(m: &MeanCi) -> String {
    match (m.mean.is_nan(), m.ci95.is_nan()) {
        (true, _) => "–".into(),
        (false, true) => format!("{:.3}", m.mean),
        (false, false) => format!("{:.3} ± {:.3}", m.mean, m.ci95),
    }
}

/// A mean and its interval's half-width as two CSV cells.
pub(super) fn mean_ci_csv(m: &MeanCi) -> String {
    format!("{},{}", csv_number(m.mean), csv_number(m.ci95))
}

/// Writes `text` to `path` atomically (veer-host's output rule).
pub(super) fn put(path: &Path, text: &str) -> Result<()> {
    veer_host::output::write_atomically(path, |w| std::io::Write::write_all(w, text.as_bytes()))?;
    Ok(())
}

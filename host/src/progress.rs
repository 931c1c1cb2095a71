//! Progress bars: one style for every long job, whose `{rate}` is a whole number per second
//! (indicatif's `{per_sec}` prints "367,642.7435/s" while a training warms up).

use indicatif::{ProgressState, ProgressStyle};

/// `template` (indicatif's syntax) with the key `{rate}`: the bar's items per second, rounded
/// to a whole number. A template indicatif refuses falls back to its default bar.
pub fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template)
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = write!(w, "{:.0}", s.per_sec());
        })
}

//! Noise sweeps: the σ grid, the runs, their CSV, table and figure.

use super::*;

/// A σ grid `lo:hi:step` (inclusive of `hi` up to rounding), a comma list, or one value; every
/// value in [0, 1].
pub fn parse_grid(s: &str) -> Result<Vec<f32>, String> {
    let num = |t: &str| -> Result<f64, String> {
        let v: f64 = t
            .trim()
            .parse()
            .map_err(|_| format!("'{t}' is not a number"))?;
        if !v.is_finite() {
            return Err(format!("'{t}' is not finite"));
        }
        Ok(v)
    };
    let values: Vec<f64> = if s.contains(':') {
        let p: Vec<&str> = s.split(':').collect();
        let [lo, hi, step] = p[..] else {
            return Err(format!("expected LO:HI:STEP, got '{s}'"));
        };
        let (lo, hi, step) = (num(lo)?, num(hi)?, num(step)?);
        if step <= 0.0 || hi < lo {
            return Err(format!("'{s}': need LO <= HI and STEP > 0"));
        }
        let n = ((hi - lo) / step + 1e-9).floor() as usize + 1;
        if n > 1000 {
            return Err(format!("'{s}' has {n} values, at most 1000"));
        }
        (0..n)
            .map(|i| ((lo + i as f64 * step) * 1e9).round() / 1e9)
            .collect()
    } else {
        s.split(',').map(num).collect::<Result<_, _>>()?
    };
    if let Some(v) = values.iter().find(|v| !(0.0..=1.0).contains(*v)) {
        return Err(format!("value {v} is out of range (must be in [0, 1])"));
    }
    Ok(values.into_iter().map(|v| v as f32).collect())
}

/// One point of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// The noise model.
    pub kind: NoiseKind,
    /// σ (p for dropout).
    pub value: f32,
    /// The tallies.
    pub summary: Summary,
}

/// Runs every (model, value) pair. A zero value is the noiseless loop for every model, so it is
/// run once and shared.
pub fn sweep(
    actor: &ActorFile,
    set: &ScenarioSet,
    kinds: &[NoiseKind],
    values: &[f32],
    seed: u64,
    mut progress: impl FnMut(&SweepPoint),
) -> Result<Vec<SweepPoint>, SimError> {
    let preset = set.preset();
    // Check every parameter before the first (long) run.
    for &k in kinds {
        for &v in values {
            k.noise(&preset, v)?;
        }
    }
    check_pair(actor, set)?;
    let mut noiseless: Option<Summary> = None;
    let mut points = Vec::new();
    for &kind in kinds {
        for &value in values {
            let noise = kind.noise(&preset, value)?;
            let summary = match (noise.is_none(), &noiseless) {
                (true, Some(s)) => s.clone(),
                _ => {
                    let (results, _) = run_set(actor, set, &noise, seed, None)?;
                    let s = summary(set, &results);
                    if noise.is_none() {
                        noiseless = Some(s.clone());
                    }
                    s
                }
            };
            let p = SweepPoint {
                kind,
                value,
                summary,
            };
            progress(&p);
            points.push(p);
        }
    }
    Ok(points)
}

/// The sweep as CSV: `noise_model,value,scenarios,successes,success_ratio,ratio_n1,ratio_n2,ratio_n3`.
pub fn sweep_csv(points: &[SweepPoint]) -> String {
    let mut out = String::from(
        "noise_model,value,scenarios,successes,success_ratio,ratio_n1,ratio_n2,ratio_n3\n",
    );
    for p in points {
        let s = &p.summary;
        let _ = write!(
            out,
            "{},{},{},{},{:.4}",
            p.kind.name(),
            p.value,
            s.overall.count,
            s.overall.successes,
            s.overall.ratio()
        );
        for t in &s.per_n {
            if t.count > 0 {
                let _ = write!(out, ",{:.4}", t.ratio());
            } else {
                out.push(',');
            }
        }
        out.push('\n');
    }
    out
}

/// The sweep as a text table: one row per value, one success-ratio column per model.
pub fn sweep_table(kinds: &[NoiseKind], values: &[f32], points: &[SweepPoint]) -> String {
    let mut out = format!("{:>8}", "sigma/p");
    for k in kinds {
        let _ = write!(out, " {:>15}", k.name());
    }
    out.push('\n');
    for &v in values {
        let _ = write!(out, "{v:>8.3}");
        for &k in kinds {
            match points.iter().find(|p| p.kind == k && p.value == v) {
                Some(p) => {
                    let _ = write!(out, " {:>15.4}", p.summary.overall.ratio());
                }
                None => {
                    let _ = write!(out, " {:>15}", "");
                }
            }
        }
        out.push('\n');
    }
    out
}

/// The sweep figure: success ratio against σ (p for dropout), one line per noise model.
#[cfg(feature = "plot")]
pub fn sweep_plot(path: &Path, title: &str, points: &[SweepPoint]) -> Result<(), SimError> {
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for k in NoiseKind::ALL {
        let pts: Vec<(f64, f64)> = points
            .iter()
            .filter(|p| p.kind == k)
            .map(|p| (f64::from(p.value), p.summary.overall.ratio()))
            .collect();
        if !pts.is_empty() {
            let label = match k {
                NoiseKind::Multiplicative => "multiplicative N(1, σ) (paper)",
                NoiseKind::Additive => "additive N(0, σ·d_s), N(0, σ·u_s)",
                NoiseKind::Dropout => "dropout, p = σ",
            };
            series.push((label.into(), pts));
        }
    }
    veer_host::plot::success_lines(path, title, "σ (dropout: p)", &series)?;
    Ok(())
}

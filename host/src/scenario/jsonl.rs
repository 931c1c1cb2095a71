//! JSON Lines interchange of scenarios (docs/formats.md has the schema).
//!
//! One JSON object per line:
//! `{"model":"point-mass","agent":{"x":0,"y":0,"psi":0,"u":1.5,"v":0,"r":0.02},
//!   "obstacles":[{"x":12.1,"y":-3.4,"heading":2.1,"speed":1.2}],"n_obst":1,
//!   "cr":0.4958677,"cr_hits":60,"cr_cells":121}`
//!
//! Export writes every record of a scenario file. Import parses each line, checks it
//! (the file's convention: the agent starts at x = y = ψ = v = 0; `n_obst` equals the number of
//! obstacles; one model throughout), validates it through `veer_core::scenario::Scenario::new`
//! (which rejects NaN/∞, negative speeds, no obstacle or more than 3) and recomputes the CR with
//! veer-core on the grid, warning where the line's `cr_hits`, `cr` or `cr_cells` disagree. The
//! recomputed CR is what is stored. Every error names its line (1-based).

use super::format::{outside_ranges, FileError, FormatError, Record, MAX_GRID_CELLS};
use super::pool::{write_atomically, ScenarioFile};
use crate::input::Limit;
use crate::model::ModelKind;
use crate::with_model;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use veer_core::obstacle::Obstacle;
use veer_core::preset::RiskProfile;
use veer_core::risk::{collision_risk, Grid};
use veer_core::scenario::Scenario;
use veer_core::state::State;

/// The agent's initial state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JsonAgent {
    /// x, m.
    pub x: f32,
    /// y, m.
    pub y: f32,
    /// Heading ψ, rad.
    pub psi: f32,
    /// Surge u, m/s.
    pub u: f32,
    /// Sway v, m/s.
    pub v: f32,
    /// Yaw rate r, 1/s.
    pub r: f32,
}

/// An obstacle at t = 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JsonObstacle {
    /// x, m.
    pub x: f32,
    /// y, m.
    pub y: f32,
    /// Heading, rad.
    pub heading: f32,
    /// Speed, m/s (≥ 0).
    pub speed: f32,
}

/// One line of a scenario JSONL file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JsonScenario {
    /// `point-mass`, `robot` or `kvlcc2`.
    pub model: String,
    /// Initial state of the agent.
    pub agent: JsonAgent,
    /// The obstacles (1 to 3).
    pub obstacles: Vec<JsonObstacle>,
    /// Number of obstacles (must equal `obstacles.len()`).
    pub n_obst: usize,
    /// CR as a fraction, cr_hits / cr_cells.
    pub cr: f64,
    /// Colliding grid actions.
    pub cr_hits: u32,
    /// Grid actions (121 for 11 × 11).
    pub cr_cells: u32,
}

impl JsonScenario {
    /// The line of a record.
    pub fn from_record(model: ModelKind, cells: u32, r: &Record) -> Self {
        JsonScenario {
            model: model.name().to_string(),
            agent: JsonAgent {
                x: 0.0,
                y: 0.0,
                psi: 0.0,
                u: r.u0,
                v: 0.0,
                r: r.r0,
            },
            obstacles: r
                .used_obstacles()
                .iter()
                .map(|o| JsonObstacle {
                    x: o.x,
                    y: o.y,
                    heading: o.psi,
                    speed: o.speed,
                })
                .collect(),
            n_obst: usize::from(r.n_obst),
            cr: r.cr(cells),
            cr_hits: u32::from(r.hits),
            cr_cells: cells,
        }
    }
}

/// Errors of JSONL export and import.
#[derive(Debug, thiserror::Error)]
pub enum JsonlError {
    /// An I/O error.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause (shown in the message, so not also a `source`).
        error: std::io::Error,
    },
    /// A bad line.
    #[error("{path}:{line}: {message}")]
    Line {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// No scenario in the file.
    #[error("{0}: no scenario lines")]
    Empty(PathBuf),
    /// A scenario-file problem.
    #[error(transparent)]
    Format(#[from] FormatError),
}

/// Writes every record of `file` to `out` as JSONL (temp file + rename); returns the count.
pub fn export(file: &ScenarioFile, out: &Path) -> Result<u64, JsonlError> {
    let all: Vec<u64> = (0..file.len()).collect();
    export_records(file, &all, out)
}

/// Writes records `indices` of `file` (in that order, repeats allowed) as JSON Lines to `out`,
/// atomically; returns the number of lines.
pub fn export_records(file: &ScenarioFile, indices: &[u64], out: &Path) -> Result<u64, JsonlError> {
    let h = *file.header();
    let mut first_err = None;
    write_atomically(out, |w| {
        for &i in indices {
            // Only valid scenarios are written (a record with u = NaN would become `null`).
            let checked = file.record(i).and_then(|r| {
                r.scenario().map(|_| r).map_err(|e| FormatError::BadRecord {
                    index: i,
                    reason: e.to_string(),
                })
            });
            match checked {
                Ok(r) => {
                    let line = JsonScenario::from_record(h.model, h.cells(), &r);
                    serde_json::to_writer(&mut *w, &line).map_err(std::io::Error::other)?;
                    w.write_all(b"\n")?;
                }
                Err(e) => {
                    first_err = Some(e);
                    return Err(std::io::Error::other("bad record"));
                }
            }
        }
        Ok(())
    })
    .map_err(|e| match first_err.take() {
        Some(f) => JsonlError::Format(f),
        None => e.into(),
    })?;
    Ok(indices.len() as u64)
}

/// What an import produced.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The model of every line.
    pub model: ModelKind,
    /// The records, CR recomputed.
    pub records: Vec<Record>,
    /// Disagreements between a line's CR and veer-core's (line-numbered).
    pub warnings: Vec<String>,
}

/// Reads and validates a JSONL file (module docs). `model`, if given, must be every line's; the CR
/// is recomputed under `profile`.
pub fn import(
    path: &Path,
    grid: Grid,
    model: Option<ModelKind>,
    profile: RiskProfile,
) -> Result<Imported, JsonlError> {
    let bytes = crate::input::read(path, Limit::SCENARIOS).map_err(|error| JsonlError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    import_bytes(&bytes, path, grid, model, profile)
}

/// [`import`] of a file's bytes (`path` labels the messages): UTF-8 is checked line by line, so
/// an invalid byte is reported with its line; a UTF-8 byte-order mark at the start is skipped.
pub fn import_bytes(
    bytes: &[u8],
    path: &Path,
    grid: Grid,
    model: Option<ModelKind>,
    profile: RiskProfile,
) -> Result<Imported, JsonlError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut lines = Vec::new();
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = std::str::from_utf8(raw).map_err(|e| JsonlError::Line {
            path: path.to_path_buf(),
            line: i + 1,
            message: format!("not UTF-8 (invalid byte at column {})", e.valid_up_to() + 1),
        })?;
        let line = line.strip_suffix('\r').unwrap_or(line);
        if !line.trim().is_empty() {
            lines.push((i + 1, line));
        }
    }
    let err = |line: usize, message: String| JsonlError::Line {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut parsed = Vec::with_capacity(lines.len());
    let mut kind = model;
    for (no, text) in &lines {
        let s: JsonScenario = serde_json::from_str(text).map_err(|e| {
            // JSON has no NaN or infinity literals; say so when a line tries one.
            let hint = if ["NaN", "nan", "Infinity", "inf"]
                .iter()
                .any(|w| text.contains(w))
            {
                " (NaN and infinite values are not allowed: every value must be a finite number)"
            } else {
                ""
            };
            err(*no, format!("invalid scenario JSON: {e}{hint}"))
        })?;
        let m = ModelKind::from_name(&s.model)
            .ok_or_else(|| err(*no, format!("unknown model `{}`", s.model)))?;
        match kind {
            Some(k) if k != m => {
                return Err(err(
                    *no,
                    format!("model `{m}` differs from `{k}` (one model per file)"),
                ))
            }
            _ => kind = Some(m),
        }
        let a = s.agent;
        let agent = State::new(a.x, a.y, a.psi, a.u, a.v, a.r);
        let obstacles: Vec<Obstacle> = s
            .obstacles
            .iter()
            .map(|o| Obstacle {
                x: o.x,
                y: o.y,
                psi: o.heading,
                speed: o.speed,
            })
            .collect();
        let scenario = Scenario::new(agent, &obstacles).map_err(|e| err(*no, e.to_string()))?;
        if (a.x, a.y, a.psi, a.v) != (0.0, 0.0, 0.0, 0.0) {
            return Err(err(
                *no,
                format!(
                    "the agent must start at x = y = psi = v = 0 (got x {}, y {}, psi {}, v {}): \
                     scenario files store only u0 and r0",
                    a.x, a.y, a.psi, a.v
                ),
            ));
        }
        if s.n_obst != obstacles.len() {
            return Err(err(
                *no,
                format!(
                    "n_obst is {} but {} obstacles are listed",
                    s.n_obst,
                    obstacles.len()
                ),
            ));
        }
        parsed.push((*no, s, scenario));
    }
    let model = kind.ok_or_else(|| JsonlError::Empty(path.to_path_buf()))?;
    let cells = grid.cells();
    if cells > MAX_GRID_CELLS {
        let (n_u, n_r) = (grid.n_u(), grid.n_r());
        return Err(FormatError::File(FileError::BadGrid { n_u, n_r }).into());
    }
    // Every record within the ranges the header will declare (the model's preset).
    let preset = model.preset().with_profile(profile);
    for (no, _, scenario) in &parsed {
        if let Some((_, message)) = outside_ranges(&preset, scenario) {
            return Err(err(*no, message));
        }
    }
    let mut warnings = Vec::new();
    let records = with_model!(model, profile, |m| {
        parsed
            .iter()
            .map(|(no, s, scenario)| {
                let hits = collision_risk(&m, scenario, &grid).hits;
                let cr = f64::from(hits) / f64::from(cells);
                if s.cr_cells != cells || s.cr_hits != hits || (s.cr - cr).abs() > 1e-6 {
                    warnings.push(format!(
                        "line {no}: the file says CR {}/{} ({}), veer-core computes {hits}/{cells} \
                         ({cr:.6}); stored veer-core's",
                        s.cr_hits, s.cr_cells, s.cr
                    ));
                }
                Record::of(scenario, hits as u16)
            })
            .collect::<Vec<_>>()
    });
    Ok(Imported {
        model,
        records,
        warnings,
    })
}

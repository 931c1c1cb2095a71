//! Import of the authors' plain-text scenario layout (their published training and validation
//! sets), with the agreement between their stored CR and veer's.
//!
//! The layout is a directory of seven files, one scenario a line, the same number of lines each,
//! named as below or with `.txt` as the authors publish them (`U0.txt`, …):
//!
//! | file | one line |
//! |---|---|
//! | `U0`, `R0` | the agent's initial surge u₀ (m/s) and yaw rate r₀ (1/s) |
//! | `OBST_X0`, `OBST_Y0` | the obstacles' positions, comma-separated, **after the first step Δt** |
//! | `OBST_VX0`, `OBST_VY0` | their velocity components (m/s), comma-separated |
//! | `CR` | the scenario's CR as a fraction k/121 |
//!
//! The agent starts at the origin with heading 0 and v = 0 (veer's convention too). Because the
//! positions are those after one step, the t = 0 position is X0 − v·Δt (Δt of the model's preset).
//! The CR is recomputed with veer-core under the chosen profile; [`Agreement`] compares it with
//! the stored one (their action order (a_r, a_u) does not change a count).

use super::format::{outside_ranges, Ranged, Record};
use crate::input::Limit;
use crate::model::ModelKind;
use crate::with_model;
use std::path::{Path, PathBuf};
use veer_core::obstacle::Obstacle;
use veer_core::preset::RiskProfile;
use veer_core::risk::{collision_risk, Grid};
use veer_core::scenario::Scenario;
use veer_core::state::State;

/// The seven files, in the order they are read.
pub const FILES: [&str; 7] = [
    "U0", "R0", "OBST_X0", "OBST_Y0", "OBST_VX0", "OBST_VY0", "CR",
];

/// Where `OBST_X0` and `CR` are in [`FILES`].
const OBST_X0: usize = 2;
const CR: usize = 6;

/// What can be wrong with an authors-layout directory.
#[derive(Debug, thiserror::Error)]
pub enum AuthorsError {
    /// A file could not be read.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        error: std::io::Error,
    },
    /// The files disagree on the number of scenarios.
    #[error("{dir}: {file} has {found} lines, U0 has {expected}")]
    LineCount {
        /// The directory.
        dir: PathBuf,
        /// The file that differs.
        file: &'static str,
        /// Its lines.
        found: usize,
        /// U0's lines.
        expected: usize,
    },
    /// A bad line.
    #[error("{path}:{line}: {message}")]
    Line {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// No scenario at all.
    #[error("{0}: no scenarios")]
    Empty(PathBuf),
}

/// How the stored CR compares with veer's recomputation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Agreement {
    /// Scenarios compared.
    pub scenarios: usize,
    /// Same hit count.
    pub exact: usize,
    /// Hit counts within ±1.
    pub within_one: usize,
    /// Mean of (veer's hits − the stored hits).
    pub mean_difference: f64,
}

impl Agreement {
    /// One line for the CLI.
    pub fn summary(&self) -> String {
        let share = |k: usize| 100.0 * k as f64 / self.scenarios.max(1) as f64;
        format!(
            "CR agreement with the files over {} scenarios: exact {:.1} %, within ±1 hit {:.1} %, \
             mean difference {:+.2} hits (veer − file)",
            self.scenarios,
            share(self.exact),
            share(self.within_one),
            self.mean_difference
        )
    }
}

/// The imported records (CR recomputed) and the agreement.
#[derive(Debug, Clone)]
pub struct AuthorsImport {
    /// The records, in line order, with veer's CR.
    pub records: Vec<Record>,
    /// Stored hits of each line (round(CR · cells)).
    pub stored_hits: Vec<u32>,
    /// Stored against recomputed CR.
    pub agreement: Agreement,
}

fn numbers(path: &Path, line: usize, text: &str) -> Result<Vec<f32>, AuthorsError> {
    let bad = |message: String| AuthorsError::Line {
        path: path.to_path_buf(),
        line,
        message,
    };
    text.split(',')
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(|t| match t.parse::<f64>() {
            // Read as f64 first, so that a finite value beyond f32 is named as such.
            Ok(v) if v.is_finite() => {
                let narrow = v as f32;
                if narrow.is_finite() {
                    Ok(narrow)
                } else {
                    Err(bad(format!(
                        "`{t}` is beyond the range of f32 (±3.4e38) that scenario files hold"
                    )))
                }
            }
            Ok(_) => Err(bad(format!("`{t}` is not a finite number"))),
            Err(_) => Err(bad(format!("`{t}` is not a number"))),
        })
        .collect()
}

/// The non-blank lines of a file's `text` with their 1-based line numbers, a UTF-8 byte-order
/// mark at the start skipped (spreadsheet exports write one).
fn data_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.strip_prefix('\u{feff}')
        .unwrap_or(text)
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| (i + 1, l))
}

/// Reads the directory `dir` as `model`'s scenarios (module docs) and recomputes their CR on
/// `grid` under `profile`. Each file may be named as in [`FILES`] or, as the authors publish
/// them, with `.txt` (`U0.txt`, …); both names in one directory are refused as ambiguous.
pub fn import(
    dir: &Path,
    model: ModelKind,
    grid: Grid,
    profile: RiskProfile,
) -> Result<AuthorsImport, AuthorsError> {
    let mut paths: [PathBuf; FILES.len()] = Default::default();
    let mut texts: [String; FILES.len()] = Default::default();
    for ((path, text), name) in paths.iter_mut().zip(&mut texts).zip(FILES) {
        *path = find(dir, name)?;
        *text = crate::input::read_to_string(path, Limit::SCENARIOS).map_err(|error| {
            AuthorsError::Io {
                path: path.clone(),
                error,
            }
        })?;
    }
    parse_files(
        dir,
        &paths,
        &texts.each_ref().map(String::as_str),
        model,
        grid,
        profile,
    )
}

/// The file `name` of `dir`: `name` or `name.txt`, whichever is there.
fn find(dir: &Path, name: &str) -> Result<PathBuf, AuthorsError> {
    let bare = dir.join(name);
    let txt = dir.join(format!("{name}.txt"));
    let fail = |message: String| AuthorsError::Io {
        path: bare.clone(),
        error: std::io::Error::new(std::io::ErrorKind::NotFound, message),
    };
    match (bare.is_file(), txt.is_file()) {
        (true, false) => Ok(bare),
        (false, true) => Ok(txt),
        (true, true) => Err(fail(format!(
            "both {name} and {name}.txt are here: keep one"
        ))),
        (false, false) => Err(fail(format!("no file {name} or {name}.txt"))),
    }
}

/// [`import`] of the seven files' contents (`texts`, in [`FILES`] order; `dir` only names them in
/// errors): the parser, apart from the reading.
pub fn parse(
    dir: &Path,
    texts: &[&str; FILES.len()],
    model: ModelKind,
    grid: Grid,
    profile: RiskProfile,
) -> Result<AuthorsImport, AuthorsError> {
    let paths = FILES.map(|name| dir.join(name));
    parse_files(dir, &paths, texts, model, grid, profile)
}

/// [`parse`] with the files' own `paths` (in [`FILES`] order) for the errors.
fn parse_files(
    dir: &Path,
    paths: &[PathBuf; FILES.len()],
    texts: &[&str; FILES.len()],
    model: ModelKind,
    grid: Grid,
    profile: RiskProfile,
) -> Result<AuthorsImport, AuthorsError> {
    // Per file, per scenario: (the file's own line number, the values on it).
    let mut columns: Vec<Vec<(usize, Vec<f32>)>> = Vec::with_capacity(FILES.len());
    for ((name, text), path) in FILES.into_iter().zip(texts).zip(paths) {
        let rows = data_lines(text)
            .map(|(line, l)| Ok((line, numbers(path, line, l)?)))
            .collect::<Result<Vec<_>, AuthorsError>>()?;
        if let Some(first) = columns.first() {
            if rows.len() != first.len() {
                return Err(AuthorsError::LineCount {
                    dir: dir.to_path_buf(),
                    file: name,
                    found: rows.len(),
                    expected: first.len(),
                });
            }
        }
        columns.push(rows);
    }
    let n = columns.first().map_or(0, Vec::len);
    if n == 0 {
        return Err(AuthorsError::Empty(dir.to_path_buf()));
    }
    // An error in scenario i names file c and the line scenario i is on in that file.
    let bad = |file: usize, i: usize, message: String| AuthorsError::Line {
        path: paths[file].clone(),
        line: columns[file][i].0,
        message,
    };
    let cells = grid.cells();
    let preset = model.preset().with_profile(profile);
    let mut scenarios = Vec::with_capacity(n);
    let mut stored_hits = Vec::with_capacity(n);
    // Scenario i is line i of every file: the columns transposed into rows.
    let rows = (0..n).map(|i| {
        columns
            .iter()
            .map(|c| c[i].1.as_slice())
            .collect::<Vec<_>>()
    });
    for (i, row) in rows.enumerate() {
        let one = |c: usize| -> Result<f32, AuthorsError> {
            match row[c] {
                [v] => Ok(*v),
                v => Err(bad(c, i, format!("{} values, expected one", v.len()))),
            }
        };
        let (u0, r0, cr) = (one(0)?, one(1)?, one(CR)?);
        let [x, y, vx, vy] = [row[2], row[3], row[4], row[5]];
        if y.len() != x.len() || vx.len() != x.len() || vy.len() != x.len() {
            return Err(bad(
                OBST_X0,
                i,
                format!(
                    "obstacle counts differ across OBST_X0/Y0/VX0/VY0: {}/{}/{}/{}",
                    x.len(),
                    y.len(),
                    vx.len(),
                    vy.len()
                ),
            ));
        }
        if !(0.0..=1.0).contains(&cr) {
            return Err(bad(CR, i, format!("CR {cr} is not in [0, 1]")));
        }
        let obstacles: Vec<Obstacle> = (0..x.len())
            .map(|k| {
                let heading = libm::atan2f(vy[k], vx[k]);
                Obstacle {
                    x: x[k] - vx[k] * preset.dt,
                    y: y[k] - vy[k] * preset.dt,
                    psi: if heading < 0.0 {
                        heading + std::f32::consts::TAU
                    } else {
                        heading
                    },
                    speed: libm::hypotf(vx[k], vy[k]),
                }
            })
            .collect();
        let agent = State::new(0.0, 0.0, 0.0, u0, 0.0, r0);
        let scenario =
            Scenario::new(agent, &obstacles).map_err(|e| bad(OBST_X0, i, e.to_string()))?;
        if let Some((field, message)) = outside_ranges(&preset, &scenario) {
            let file = match field {
                Ranged::U0 => 0,
                Ranged::R0 => 1,
            };
            return Err(bad(file, i, message));
        }
        scenarios.push(scenario);
        stored_hits.push((f64::from(cr) * f64::from(cells)).round() as u32);
    }
    let hits: Vec<u32> = with_model!(model, profile, |m| scenarios
        .iter()
        .map(|s| collision_risk(&m, s, &grid).hits)
        .collect());
    let mut agreement = Agreement {
        scenarios: n,
        ..Agreement::default()
    };
    let mut sum = 0i64;
    for (&h, &s) in hits.iter().zip(&stored_hits) {
        let d = i64::from(h) - i64::from(s);
        agreement.exact += usize::from(d == 0);
        agreement.within_one += usize::from(d.abs() <= 1);
        sum += d;
    }
    agreement.mean_difference = sum as f64 / n as f64;
    let records = scenarios
        .iter()
        .zip(&hits)
        .map(|(s, &h)| Record::of(s, h.min(u32::from(u16::MAX)) as u16))
        .collect();
    Ok(AuthorsImport {
        records,
        stored_hits,
        agreement,
    })
}

/// Writes `records` in the authors' layout into `dir` (created if missing): the inverse of
/// [`import`] up to f32 printing, for fixtures and round trips. `cells` is the CR denominator.
pub fn write(dir: &Path, model: ModelKind, records: &[Record], cells: u32) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let dt = model.preset().dt;
    let mut out: [String; 7] = Default::default();
    for r in records {
        let obs = r.used_obstacles();
        let join = |f: &dyn Fn(&Obstacle) -> f32| {
            obs.iter()
                .map(|o| f(o).to_string())
                .collect::<Vec<_>>()
                .join(",")
        };
        let fields = [
            r.u0.to_string(),
            r.r0.to_string(),
            join(&|o| o.x + o.velocity().0 * dt),
            join(&|o| o.y + o.velocity().1 * dt),
            join(&|o| o.velocity().0),
            join(&|o| o.velocity().1),
            (f64::from(r.hits) / f64::from(cells.max(1))).to_string(),
        ];
        for (o, f) in out.iter_mut().zip(fields) {
            o.push_str(&f);
            o.push('\n');
        }
    }
    for (name, text) in FILES.iter().zip(&out) {
        std::fs::write(dir.join(name), text)?;
    }
    Ok(())
}

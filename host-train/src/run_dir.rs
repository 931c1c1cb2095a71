//! A training run's directory: the one place that knows its files, their names and how each is
//! written and read.
//!
//! | file | written by | what |
//! |---|---|---|
//! | `config.toml` | `train`, at the start | the exact [`TrainConfig`] and the veer version |
//! | `checkpoint.bin` | `train`, at checkpoints and the end | TD3 + loop state (`train::checkpoint`) |
//! | `metrics.csv` | `train`, at every validation | one [`MetricsRow`] a line, [`COLUMNS`] |
//! | `learning_curve.png` | `train`, with `metrics.csv` | validation success over steps |
//! | `actor.veer`, `actor.onnx` | `train` (ONNX at the end, feature `onnx`) | the latest actor |
//! | `done.json` | `study run` / `study task`, last | the study's outcome of the run |
//! | `run.lock` | `train`, while it runs | the pid of the process writing the run ([`RunDir::lock`]) |
//!
//! Every file is written whole by [`veer_host::output::write_atomically`] (temp file + rename),
//! so a reader sees the old file or the new one, never half of one. `metrics.csv` is read by
//! column name, so a column added or moved in a later version cannot shift what a reader takes
//! for the success ratio; an unknown or missing column is an error naming the file and the column.

use crate::config::TrainConfig;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use veer_host::eval::CR_BINS;
use veer_host::input::{self, Limit};

/// The directory of one training run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunDir {
    path: PathBuf,
}

impl RunDir {
    /// The configuration of the run.
    pub const CONFIG: &'static str = "config.toml";
    /// TD3's state and the loop's, to resume from.
    pub const CHECKPOINT: &'static str = "checkpoint.bin";
    /// The validation curve.
    pub const METRICS: &'static str = "metrics.csv";
    /// The validation curve as a figure.
    pub const CURVE: &'static str = "learning_curve.png";
    /// The latest actor, veer's weights file.
    pub const ACTOR: &'static str = "actor.veer";
    /// The actor of the best validation so far, counting only validations after `qat_from`
    /// when the run has one (those actors are on the int8 grid); the first of equal ones.
    pub const ACTOR_BEST: &'static str = "actor-best.veer";
    /// The final actor as ONNX.
    pub const ACTOR_ONNX: &'static str = "actor.onnx";
    /// A study's outcome of the run, written last.
    pub const DONE: &'static str = "done.json";
    /// The lock of the process writing the run.
    pub const LOCK: &'static str = "run.lock";

    /// Every file a run directory may hold.
    pub const FILES: [&'static str; 9] = [
        Self::CONFIG,
        Self::CHECKPOINT,
        Self::METRICS,
        Self::CURVE,
        Self::ACTOR,
        Self::ACTOR_BEST,
        Self::ACTOR_ONNX,
        Self::DONE,
        Self::LOCK,
    ];

    /// Refuses `out` as an output path when it is one of this run's files, existing (also
    /// through a link) or still to be written (`done.json` of a running run): a command that
    /// reads the run must not write over it.
    pub fn refuse_as_output(&self, out: &Path) -> Result<()> {
        let files: Vec<PathBuf> = Self::FILES.iter().map(|f| self.file(f)).collect();
        veer_host::output::refuse_same_file(out, files.iter().map(PathBuf::as_path))?;
        let here = std::fs::canonicalize(&self.path).ok();
        let parent = out
            .parent()
            .map(|p| {
                if p.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    p
                }
            })
            .and_then(|p| std::fs::canonicalize(p).ok());
        let name = out.file_name().and_then(|n| n.to_str());
        if let (Some(h), Some(p), Some(n)) = (here, parent, name) {
            anyhow::ensure!(
                h != p || !Self::FILES.contains(&n),
                "{}: is the run directory {}'s {n}: choose another output path",
                out.display(),
                self.path.display()
            );
        }
        Ok(())
    }

    /// The run directory at `path` (nothing is created).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        RunDir { path: path.into() }
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The path of the run's file `name` (one of the constants).
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Whether a checkpoint is there: the run has started.
    pub fn has_checkpoint(&self) -> bool {
        self.file(Self::CHECKPOINT).exists()
    }

    /// Creates the directory (and its parents).
    pub fn create(&self) -> Result<()> {
        Ok(veer_host::output::create_dir(&self.path)?)
    }

    /// Locks the (existing) directory for this process until the lock is dropped: a second
    /// writer is refused with this process's pid (veer_host::lock).
    pub fn lock(&self) -> Result<veer_host::lock::Lock> {
        Ok(veer_host::lock::Lock::acquire(
            &self.file(Self::LOCK),
            format!("run directory {}", self.path.display()),
        )?)
    }

    /// Writes the run's file `name` whole, atomically.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<()> {
        Ok(veer_host::output::write_bytes(&self.file(name), bytes)?)
    }

    /// Reads the run's file `name` whole.
    pub fn read(&self, name: &str) -> Result<Vec<u8>> {
        let path = self.file(name);
        let limit = if name == Self::CHECKPOINT {
            Limit::CHECKPOINT
        } else {
            Limit::RECORD
        };
        input::read(&path, limit).with_context(|| format!("reading {}", path.display()))
    }

    /// `config.toml`.
    pub fn config(&self) -> Result<TrainConfig> {
        TrainConfig::read(&self.file(Self::CONFIG))
    }

    /// Writes `config.toml`, headed by the veer version that wrote it.
    pub fn write_config(&self, cfg: &TrainConfig) -> Result<()> {
        let text = format!(
            "# veer-train {} — the exact configuration of this run\n{}",
            env!("CARGO_PKG_VERSION"),
            cfg.to_toml_in(self.path())?
        );
        self.write(Self::CONFIG, text.as_bytes())
    }

    /// Writes `metrics.csv`: the header ([`COLUMNS`]) and one line per row.
    pub fn write_metrics(&self, rows: &[MetricsRow]) -> Result<()> {
        let mut csv = COLUMNS.join(",") + "\n";
        for r in rows {
            csv += &(r.csv() + "\n");
        }
        self.write(Self::METRICS, csv.as_bytes())
    }

    /// Reads `metrics.csv` by column name.
    pub fn metrics(&self) -> Result<Vec<MetricsRow>> {
        let path = self.file(Self::METRICS);
        let text = String::from_utf8(self.read(Self::METRICS)?)
            .with_context(|| format!("{}: not UTF-8 text", path.display()))?;
        parse_metrics(&text).map_err(|e| anyhow::anyhow!("{}:{e}", path.display()))
    }

    /// The validation curve: (step, success) of every row of `metrics.csv`.
    pub fn curve(&self) -> Result<Vec<(u64, f64)>> {
        Ok(self
            .metrics()?
            .iter()
            .map(|r| (r.step, r.success))
            .collect())
    }
}

/// One line of `metrics.csv`: a validation of the actor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricsRow {
    /// Environment steps so far.
    pub step: u64,
    /// Episodes finished so far.
    pub episodes: u64,
    /// Validation success ratio, all scenarios.
    #[serde(with = "nan_as_null")]
    pub success: f64,
    /// Per N_obst (NaN for an N the validation set leaves empty).
    #[serde(with = "nan_as_null")]
    pub success_n: [f64; 3],
    /// Per CR bin (NaN for a bin the validation set leaves empty).
    #[serde(with = "nan_as_null")]
    pub success_cr: [f64; 5],
    /// Mean critic loss since the last row (NaN before the first update).
    #[serde(with = "nan_as_null")]
    pub critic_loss: f64,
    /// Mean actor loss since the last row (NaN before the first actor update).
    #[serde(with = "nan_as_null")]
    pub actor_loss: f64,
}

/// The columns of `metrics.csv`, in the order written. The CR bins are named as the CR
/// distributions name them (`bin0-0.2` is CR ∈ (0, 0.2]); a name never holds a comma.
pub const COLUMNS: [&str; 13] = [
    "step",
    "episodes",
    "success",
    "success_n1",
    "success_n2",
    "success_n3",
    "success_bin0-0.2",
    "success_bin0.2-0.4",
    "success_bin0.4-0.6",
    "success_bin0.6-0.8",
    "success_bin0.8-1",
    "critic_loss",
    "actor_loss",
];

/// The header that files written before the columns had their names (issue 24) begin with: the
/// bins named `success_cr(0,0.2]` …, whose commas split the header into 18 fields for 13 values.
/// Such a file reads as [`COLUMNS`].
fn legacy_header() -> String {
    let mut h = "step,episodes,success,success_n1,success_n2,success_n3".to_string();
    for b in CR_BINS {
        h += &format!(",success_cr{b}");
    }
    h + ",critic_loss,actor_loss"
}

impl MetricsRow {
    /// The row as a line of `metrics.csv` (no newline): the ratios to 6 decimals, the losses in
    /// 7 significant digits.
    fn csv(&self) -> String {
        let mut s = format!("{},{},{:.6}", self.step, self.episodes, self.success);
        for v in self.success_n.iter().chain(&self.success_cr) {
            s += &format!(",{v:.6}");
        }
        s + &format!(",{:.6e},{:.6e}", self.critic_loss, self.actor_loss)
    }
}

/// `metrics.csv` text → rows; an error is `LINE: message`.
fn parse_metrics(text: &str) -> std::result::Result<Vec<MetricsRow>, String> {
    let mut lines = text.lines().enumerate();
    let header = lines.next().map_or("", |(_, h)| h);
    if header.is_empty() {
        return Err("1: empty file, no header".into());
    }
    // Where each of COLUMNS is in this file.
    let at: Vec<usize> = if header == legacy_header() {
        (0..COLUMNS.len()).collect()
    } else {
        let names: Vec<&str> = header.split(',').collect();
        if let Some(u) = names.iter().find(|n| !COLUMNS.contains(n)) {
            return Err(format!(
                "1: unknown column `{u}` (the columns are {})",
                COLUMNS.join(",")
            ));
        }
        let mut at = Vec::with_capacity(COLUMNS.len());
        for c in COLUMNS {
            match names.iter().position(|n| *n == c) {
                Some(i) => at.push(i),
                None => return Err(format!("1: no column `{c}`")),
            }
        }
        at
    };
    let width = at.len();
    let mut rows = Vec::new();
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != width {
            return Err(format!(
                "{}: {} values for {width} columns",
                i + 1,
                cells.len()
            ));
        }
        let get = |c: usize| cell::<f64>(&cells, at[c], c, i + 1, "number");
        let count = |c: usize| cell::<u64>(&cells, at[c], c, i + 1, "count");
        rows.push(MetricsRow {
            step: count(0)?,
            episodes: count(1)?,
            success: get(2)?,
            success_n: [get(3)?, get(4)?, get(5)?],
            success_cr: [get(6)?, get(7)?, get(8)?, get(9)?, get(10)?],
            critic_loss: get(11)?,
            actor_loss: get(12)?,
        });
    }
    Ok(rows)
}

/// Column `COLUMNS[c]` of a line (at `cells[at]`) parsed as a `what` (its error names both).
fn cell<T: std::str::FromStr>(
    cells: &[&str],
    at: usize,
    c: usize,
    line: usize,
    what: &str,
) -> std::result::Result<T, String> {
    let text = cells[at];
    text.parse()
        .map_err(|_| format!("{line}: column `{}`: `{text}` is not a {what}", COLUMNS[c]))
}

/// JSON has no NaN: serde_json writes it as `null`, which must read back as NaN, or a run
/// validated before its first update (losses NaN), or whose validation set leaves a CR bin
/// empty, could not resume from its checkpoint.
pub(crate) mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// Floats and arrays of floats, each NaN as `null`.
    pub trait Nullable: Sized {
        /// The form on disk.
        type Repr: Serialize + for<'de> Deserialize<'de>;
        fn to_repr(&self) -> Self::Repr;
        fn from_repr(r: Self::Repr) -> Self;
    }

    fn opt(x: f64) -> Option<f64> {
        (!x.is_nan()).then_some(x)
    }

    impl Nullable for f64 {
        type Repr = Option<f64>;
        fn to_repr(&self) -> Option<f64> {
            opt(*self)
        }
        fn from_repr(r: Option<f64>) -> f64 {
            r.unwrap_or(f64::NAN)
        }
    }

    macro_rules! arrays {
        ($($n:literal)*) => {$(
            impl Nullable for [f64; $n] {
                type Repr = [Option<f64>; $n];
                fn to_repr(&self) -> Self::Repr {
                    self.map(opt)
                }
                fn from_repr(r: Self::Repr) -> Self {
                    r.map(|x| x.unwrap_or(f64::NAN))
                }
            }
        )*};
    }
    arrays!(2 3 5);

    pub fn serialize<T: Nullable, S: Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
        v.to_repr().serialize(s)
    }

    pub fn deserialize<'de, T: Nullable, D: Deserializer<'de>>(d: D) -> Result<T, D::Error> {
        Ok(T::from_repr(T::Repr::deserialize(d)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(step: u64, success: f64) -> MetricsRow {
        MetricsRow {
            step,
            episodes: step / 100,
            success,
            success_n: [0.25, f64::NAN, 0.75],
            success_cr: [f64::NAN, 0.1, 0.2, 0.3, 0.4],
            critic_loss: 0.012_345_678,
            actor_loss: f64::NAN,
        }
    }

    fn same(a: &MetricsRow, b: &MetricsRow) -> bool {
        a.csv() == b.csv()
    }

    #[test]
    fn metrics_read_back_as_written() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path());
        let rows = vec![row(20_000, 0.5), row(40_000, 0.625)];
        dir.write_metrics(&rows).unwrap();
        let back = dir.metrics().unwrap();
        assert_eq!(back.len(), 2);
        assert!(rows.iter().zip(&back).all(|(a, b)| same(a, b)));
        assert_eq!(dir.curve().unwrap(), vec![(20_000, 0.5), (40_000, 0.625)]);
    }

    #[test]
    fn columns_are_found_by_name_in_any_order() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path());
        let r = row(20_000, 0.5);
        let line = r.csv();
        let cells: Vec<&str> = line.split(',').collect();
        // The file's columns reversed: every value must still land in its field.
        let header: Vec<&str> = COLUMNS.iter().rev().copied().collect();
        let values: Vec<&str> = cells.iter().rev().copied().collect();
        let text = format!("{}\n{}\n", header.join(","), values.join(","));
        std::fs::write(dir.file(RunDir::METRICS), text).unwrap();
        assert!(same(&dir.metrics().unwrap()[0], &r));
    }

    #[test]
    fn the_legacy_header_reads_as_the_columns() {
        let r = row(20_000, 0.5);
        let text = format!("{}\n{}\n", legacy_header(), r.csv());
        assert_eq!(legacy_header().split(',').count(), 18);
        assert!(same(&parse_metrics(&text).unwrap()[0], &r));
    }

    #[test]
    fn unknown_missing_and_bad_columns_are_named() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path());
        let path = dir.file(RunDir::METRICS);
        let header = COLUMNS.join(",");
        let line = row(20_000, 0.5).csv();
        let cases = [
            (format!("{header},extra\n"), "unknown column `extra`"),
            (format!("{}\n", COLUMNS[1..].join(",")), "no column `step`"),
            (
                format!("{header}\n{}\n", line.replacen("0.500000", "half", 1)),
                "column `success`: `half`",
            ),
            (format!("{header}\n1,2\n"), "2: 2 values for 13 columns"),
        ];
        for (text, want) in cases {
            std::fs::write(&path, text).unwrap();
            let e = format!("{:#}", dir.metrics().unwrap_err());
            assert!(
                e.contains(want) && e.contains(&path.display().to_string()),
                "{e}"
            );
        }
    }
}

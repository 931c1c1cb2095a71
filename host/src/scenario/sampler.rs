//! Drawing scenarios from a pool to follow a target CR distribution and obstacle ratio (SPEC §5).
//!
//! A draw takes three steps: N_obst by the obstacle ratio, the CR level (hits) by the CR weights,
//! then a record uniformly (with replacement) from the pool's bucket (N_obst, hits).
//!
//! # Levels missing from the pool
//! A level of positive weight with no record for some N_obst cannot be drawn. The weights of that
//! N are renormalised over the levels present, and an N without any present level of positive
//! weight is dropped and the ratio renormalised over the other N. Each such change is reported
//! once, as a warning on stderr when the sampler is built (and in [`Sampler::warnings`]);
//! [`Sampler::target`] is the joint distribution actually sampled, after renormalisation.

use super::format::{FormatError, Identity};
use super::pool::ScenarioFile;
use super::rng::{below, stream, unit};
use crate::input::Limit;
use rand_chacha::ChaCha8Rng;
use std::fmt;
use std::path::Path;

/// Errors of distributions, ratios and samplers.
#[derive(Debug, thiserror::Error)]
pub enum SamplerError {
    /// A CR distribution that does not parse.
    #[error("bad CR distribution `{spec}`: {reason}")]
    BadDistribution {
        /// The text given.
        spec: String,
        /// What is wrong.
        reason: String,
    },
    /// An obstacle ratio that does not parse.
    #[error("bad obstacle ratio `{0}`: expected a/b/c with non-negative numbers, not all 0 (e.g. 1/2/4)")]
    BadRatio(String),
    /// Nothing in the pool can be drawn.
    #[error("CR distribution {0}: the pool has no record at any level of positive weight for any N_obst of positive ratio")]
    NothingToDraw(String),
    /// More records than the index holds.
    #[error("pool of {0} records is too large to index (at most 2^32 − 1)")]
    PoolTooLarge(u64),
    /// A prefix longer than the pool.
    #[error("the first {asked} records of a pool of {records} were asked for")]
    PrefixTooLong {
        /// Records asked for.
        asked: u64,
        /// Records the pool holds.
        records: u64,
    },
    /// Reading the pool failed.
    #[error(transparent)]
    Format(#[from] FormatError),
}

/// One draw of a [`Sampler`]: a pool record and the cell of the target it was drawn for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Draw {
    /// The record's index in the pool.
    pub index: u64,
    /// Its number of obstacles, 1–3.
    pub n_obst: u8,
    /// Its CR hits (CR = hits / cells).
    pub hits: u16,
}

/// A target CR distribution: weights over hits = 0..=cells.
#[derive(Debug, Clone, PartialEq)]
pub enum CrDistribution {
    /// ∝ exp(−(k/cells − μ)² / (2σ²)) over k = 1..cells−1 (SPEC §5, authors' code).
    Gaussian {
        /// μ.
        mu: f64,
        /// σ.
        sigma: f64,
    },
    /// Equal weights over k = 1..cells−1.
    Uniform,
    /// Equal weights over the levels k/cells in (lo/10, hi/10], except the last bin (0.8, 1),
    /// which excludes CR = 1.
    Bin {
        /// Lower edge in tenths.
        lo: u32,
        /// Upper edge in tenths.
        hi: u32,
    },
    /// Explicit weights for k = 1..cells−1 (120 values for the 11 × 11 grid).
    Custom(Vec<f64>),
}

/// The named distributions, in the paper's order (seven, then the five bins).
pub const NAMED: [&str; 12] = [
    "mu0-s0.2",
    "mu0-s0.3",
    "mu0-s0.5",
    "uniform",
    "mu1-s0.5",
    "mu1-s0.3",
    "mu1-s0.2",
    "bin0-0.2",
    "bin0.2-0.4",
    "bin0.4-0.6",
    "bin0.6-0.8",
    "bin0.8-1",
];

impl CrDistribution {
    /// Parses a named distribution (see [`NAMED`]), `custom:w1,w2,…` (levels 1..cells−1 in
    /// order) or `file:PATH` (the same numbers in a text file, separated by commas or
    /// whitespace, `#` starts a comment).
    pub fn parse(spec: &str) -> Result<Self, SamplerError> {
        let bad = |reason: String| SamplerError::BadDistribution {
            spec: spec.to_string(),
            reason,
        };
        let gauss = |mu, sigma| Ok(CrDistribution::Gaussian { mu, sigma });
        let bin = |lo, hi| Ok(CrDistribution::Bin { lo, hi });
        match spec {
            "mu0-s0.2" => gauss(0.0, 0.2),
            "mu0-s0.3" => gauss(0.0, 0.3),
            "mu0-s0.5" => gauss(0.0, 0.5),
            "uniform" => Ok(CrDistribution::Uniform),
            "mu1-s0.5" => gauss(1.0, 0.5),
            "mu1-s0.3" => gauss(1.0, 0.3),
            "mu1-s0.2" => gauss(1.0, 0.2),
            "bin0-0.2" => bin(0, 2),
            "bin0.2-0.4" => bin(2, 4),
            "bin0.4-0.6" => bin(4, 6),
            "bin0.6-0.8" => bin(6, 8),
            "bin0.8-1" => bin(8, 10),
            _ => {
                let text = if let Some(list) = spec.strip_prefix("custom:") {
                    list.to_string()
                } else if let Some(path) = spec.strip_prefix("file:") {
                    crate::input::read_to_string(Path::new(path), Limit::CR_LIST)
                        .map_err(|e| bad(format!("{path}: {e}")))?
                } else {
                    return Err(bad(format!(
                        "expected one of {}, custom:w1,w2,… or file:PATH",
                        NAMED.join(", ")
                    )));
                };
                let mut w = Vec::new();
                for line in text.lines() {
                    let line = line.split('#').next().unwrap_or("");
                    for tok in line.split(|c: char| c == ',' || c.is_whitespace()) {
                        if tok.is_empty() {
                            continue;
                        }
                        let v: f64 = tok
                            .parse()
                            .map_err(|_| bad(format!("`{tok}` is not a number")))?;
                        if !(v.is_finite() && v >= 0.0) {
                            return Err(bad(format!("weight {v} must be finite and >= 0")));
                        }
                        w.push(v);
                    }
                }
                // Weights are relative: scaled so the largest is 1, their sums stay finite (120
                // weights of 1e308 would otherwise sum to infinity and normalise to NaN).
                let max = w.iter().copied().fold(0.0, f64::max);
                if max <= 0.0 {
                    return Err(bad("no positive weight".into()));
                }
                Ok(CrDistribution::Custom(w.iter().map(|v| v / max).collect()))
            }
        }
    }

    /// The distribution's own mean CR on a grid of `cells`: Σ w_k · k/cells / Σ w_k over its
    /// [`weights`](Self::weights) (the nominal mean, before any renormalisation over a pool's
    /// empty levels).
    pub fn mean_cr(&self, cells: u32) -> Result<f64, SamplerError> {
        let w = self.weights(cells)?;
        let total: f64 = w.iter().sum();
        Ok(w.iter()
            .enumerate()
            .map(|(k, wk)| wk * k as f64 / f64::from(cells.max(1)))
            .sum::<f64>()
            / total)
    }

    /// Weights indexed by hits = 0..=cells (0 at hits 0 and cells for the named ones). A custom
    /// list must have cells − 1 entries.
    pub fn weights(&self, cells: u32) -> Result<Vec<f64>, SamplerError> {
        let c = cells as usize;
        let mut w = vec![0.0; c + 1];
        match self {
            CrDistribution::Gaussian { mu, sigma } => {
                for (k, wk) in w.iter_mut().enumerate().take(c).skip(1) {
                    let x = k as f64 / f64::from(cells);
                    *wk = (-(x - mu).powi(2) / (2.0 * sigma * sigma)).exp();
                }
            }
            CrDistribution::Uniform => w[1..c].fill(1.0),
            CrDistribution::Bin { lo, hi } => {
                for (k, wk) in w.iter_mut().enumerate().take(c).skip(1) {
                    // k/cells in (lo/10, hi/10] ⇔ lo·cells < 10k ≤ hi·cells (exact integers).
                    let ten_k = 10 * k as u64;
                    let (lo, hi) = (
                        u64::from(*lo) * u64::from(cells),
                        u64::from(*hi) * u64::from(cells),
                    );
                    if lo < ten_k && ten_k <= hi {
                        *wk = 1.0;
                    }
                }
            }
            CrDistribution::Custom(list) => {
                if list.len() + 1 != c {
                    return Err(SamplerError::BadDistribution {
                        spec: "custom".into(),
                        reason: format!(
                            "{} weights given, the {cells}-cell grid has {} levels 1..{}",
                            list.len(),
                            c.saturating_sub(1),
                            c.saturating_sub(1)
                        ),
                    });
                }
                w[1..c].copy_from_slice(list);
            }
        }
        Ok(w)
    }
}

impl fmt::Display for CrDistribution {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CrDistribution::Gaussian { mu, sigma } => write!(f, "mu{mu}-s{sigma}"),
            CrDistribution::Uniform => f.write_str("uniform"),
            CrDistribution::Bin { lo, hi } => {
                let t = |x: u32| {
                    if x.is_multiple_of(10) {
                        format!("{}", x / 10)
                    } else {
                        format!("{}", f64::from(x) / 10.0)
                    }
                };
                write!(f, "bin{}-{}", t(*lo), t(*hi))
            }
            CrDistribution::Custom(w) => write!(f, "custom({} weights)", w.len()),
        }
    }
}

impl std::str::FromStr for CrDistribution {
    type Err = SamplerError;
    fn from_str(s: &str) -> Result<Self, SamplerError> {
        Self::parse(s)
    }
}

/// The shares of scenarios with 1, 2 and 3 obstacles (paper Table obstacle_ratios).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleRatio(pub [f64; 3]);

impl ObstacleRatio {
    /// Parses `a/b/c` (e.g. `1/2/4`, `1/1/1`, `4/2/1`, or any non-negative numbers).
    pub fn parse(s: &str) -> Result<Self, SamplerError> {
        let parts: Vec<&str> = s.split('/').collect();
        if parts.len() != 3 {
            return Err(SamplerError::BadRatio(s.to_string()));
        }
        let mut r = [0.0; 3];
        for (x, p) in r.iter_mut().zip(&parts) {
            *x = p
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v >= 0.0)
                .ok_or_else(|| SamplerError::BadRatio(s.to_string()))?;
        }
        if r.iter().sum::<f64>() <= 0.0 {
            return Err(SamplerError::BadRatio(s.to_string()));
        }
        Ok(ObstacleRatio(r))
    }

    /// The shares, summing to 1.
    pub fn shares(&self) -> [f64; 3] {
        let s: f64 = self.0.iter().sum();
        self.0.map(|x| x / s)
    }
}

impl std::str::FromStr for ObstacleRatio {
    type Err = SamplerError;
    fn from_str(s: &str) -> Result<Self, SamplerError> {
        Self::parse(s)
    }
}

/// The records of a pool by (N_obst, hits).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PoolIndex {
    cells: u32,
    /// `buckets[n − 1][hits]`: record indices.
    buckets: [Vec<Vec<u32>>; 3],
}

impl PoolIndex {
    /// An empty index for `cells` grid cells.
    pub fn new(cells: u32) -> Self {
        let row = vec![Vec::new(); cells as usize + 1];
        PoolIndex {
            cells,
            buckets: [row.clone(), row.clone(), row],
        }
    }

    /// Indexes every record of a pool file.
    pub fn build(file: &ScenarioFile) -> Result<Self, SamplerError> {
        Self::build_first(file, file.len())
    }

    /// Indexes the first `records` records of a pool file. Record i of a pool is a pure
    /// function of (seed, i), so these are the records of the pool of that seed and size: a
    /// smaller pool without a second file (the pool-size ablation, `pool_records` of a run).
    pub fn build_first(file: &ScenarioFile, records: u64) -> Result<Self, SamplerError> {
        Self::build_first_identified(file, records).map(|(ix, _)| ix)
    }

    /// [`Self::build_first`] and the [`Identity`] of the records indexed, from one pass over
    /// them (a training's sampler, which records the identity in its checkpoints).
    pub fn build_first_identified(
        file: &ScenarioFile,
        records: u64,
    ) -> Result<(Self, Identity), SamplerError> {
        if records > file.len() {
            return Err(SamplerError::PrefixTooLong {
                asked: records,
                records: file.len(),
            });
        }
        if records >= u64::from(u32::MAX) {
            return Err(SamplerError::PoolTooLarge(records));
        }
        let mut ix = PoolIndex::new(file.header().cells());
        let mut bad = None;
        let good = file
            .records()
            .take(records as usize)
            .map_while(|r| r.map_err(|e| bad = Some(e)).ok());
        let identity = Identity::of(good.enumerate().map(|(i, r)| {
            ix.push(i as u32, r.n_obst, r.hits);
            r
        }));
        match bad {
            Some(e) => Err(e.into()),
            None => Ok((ix, identity)),
        }
    }

    /// Adds record `index` to its bucket (ignored if N or hits are out of range).
    pub fn push(&mut self, index: u32, n_obst: u8, hits: u16) {
        if let Some(b) = self
            .buckets
            .get_mut(usize::from(n_obst).wrapping_sub(1))
            .and_then(|row| row.get_mut(usize::from(hits)))
        {
            b.push(index);
        }
    }

    /// The grid cells.
    pub fn cells(&self) -> u32 {
        self.cells
    }

    /// Record indices with `n` obstacles and `hits` hits.
    pub fn bucket(&self, n: usize, hits: usize) -> &[u32] {
        self.buckets
            .get(n.wrapping_sub(1))
            .and_then(|row| row.get(hits))
            .map_or(&[], |b| b.as_slice())
    }
}

/// Draws pool record indices by (ratio, CR weights), seeded (module docs).
#[derive(Debug, Clone)]
pub struct Sampler {
    index: PoolIndex,
    /// target[n − 1][hits], summing to 1.
    target: [Vec<f64>; 3],
    /// Cumulative N shares.
    n_cdf: [f64; 3],
    /// Per N: (hits, cumulative conditional probability).
    level_cdf: [Vec<(usize, f64)>; 3],
    rng: ChaCha8Rng,
    warnings: Vec<String>,
}

/// Formats a sorted list of levels as ranges: "1-27, 30".
fn ranges(levels: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < levels.len() {
        let mut j = i;
        while j + 1 < levels.len() && levels[j + 1] == levels[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            levels[i].to_string()
        } else {
            format!("{}-{}", levels[i], levels[j])
        });
        i = j + 1;
    }
    out.join(", ")
}

impl Sampler {
    /// A sampler over `index` for `cr` and `ratio`, seeded by `seed` (ChaCha8 stream 0).
    /// Warnings about renormalisation are printed once, here, to stderr.
    pub fn new(
        index: PoolIndex,
        cr: &CrDistribution,
        ratio: &ObstacleRatio,
        seed: u64,
    ) -> Result<Self, SamplerError> {
        let s = Self::new_quiet(index, cr, ratio, seed)?;
        for w in &s.warnings {
            eprintln!("warning: {w}");
        }
        Ok(s)
    }

    /// [`Sampler::new`] without printing the warnings.
    pub fn new_quiet(
        index: PoolIndex,
        cr: &CrDistribution,
        ratio: &ObstacleRatio,
        seed: u64,
    ) -> Result<Self, SamplerError> {
        let weights = cr.weights(index.cells)?;
        let total_w: f64 = weights.iter().sum();
        let mut warnings = Vec::new();
        let mut shares = ratio.shares();
        let mut cond: [Vec<f64>; 3] = Default::default();
        for n in 1..=3 {
            let present: Vec<f64> = weights
                .iter()
                .enumerate()
                .map(|(k, &w)| {
                    if index.bucket(n, k).is_empty() {
                        0.0
                    } else {
                        w
                    }
                })
                .collect();
            let mass: f64 = present.iter().sum();
            if shares[n - 1] > 0.0 {
                let missing: Vec<usize> = (0..weights.len())
                    .filter(|&k| weights[k] > 0.0 && index.bucket(n, k).is_empty())
                    .collect();
                if mass <= 0.0 {
                    warnings.push(format!(
                        "{cr}: no pool record with N_obst = {n} at any level of positive weight; \
                         N_obst = {n} dropped and the obstacle ratio renormalised"
                    ));
                    shares[n - 1] = 0.0;
                } else if !missing.is_empty() {
                    warnings.push(format!(
                        "{cr}: N_obst = {n}: the pool has no record at hits {} ({:.2} % of the \
                         weight); renormalised over the {} levels present",
                        ranges(&missing),
                        100.0 * (1.0 - mass / total_w),
                        present.iter().filter(|&&w| w > 0.0).count()
                    ));
                }
            }
            cond[n - 1] = if mass > 0.0 {
                present.iter().map(|w| w / mass).collect()
            } else {
                vec![0.0; weights.len()]
            };
        }
        let sum: f64 = shares.iter().sum();
        if sum <= 0.0 {
            return Err(SamplerError::NothingToDraw(cr.to_string()));
        }
        let shares = shares.map(|s| s / sum);
        let target: [Vec<f64>; 3] =
            std::array::from_fn(|i| cond[i].iter().map(|p| p * shares[i]).collect());
        let mut n_cdf = [0.0; 3];
        let mut acc = 0.0;
        for (c, s) in n_cdf.iter_mut().zip(shares) {
            acc += s;
            *c = acc;
        }
        let level_cdf = std::array::from_fn(|i| {
            let mut acc = 0.0;
            cond[i]
                .iter()
                .enumerate()
                .filter(|(_, &p)| p > 0.0)
                .map(|(k, &p)| {
                    acc += p;
                    (k, acc)
                })
                .collect::<Vec<_>>()
        });
        Ok(Sampler {
            index,
            target,
            n_cdf,
            level_cdf,
            rng: stream(seed, 0),
            warnings,
        })
    }

    /// The joint distribution sampled: `target()[n − 1][hits]`, summing to 1.
    pub fn target(&self) -> &[Vec<f64>; 3] {
        &self.target
    }

    /// The renormalisation warnings (module docs).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The pool index.
    pub fn index(&self) -> &PoolIndex {
        &self.index
    }

    /// Draws a pool record from the sampler's own stream.
    pub fn draw(&mut self) -> Draw {
        let mut rng = self.rng.clone();
        let d = self.draw_with(&mut rng);
        self.rng = rng;
        d
    }

    /// The draw of episode `e`: a pure function of (`seed`, `e`) through ChaCha8 stream `e`,
    /// so a training run can resume at any episode without carrying RNG state.
    pub fn draw_at(&self, seed: u64, e: u64) -> Draw {
        self.draw_with(&mut stream(seed, e))
    }

    /// A draw using `rng`.
    pub fn draw_with(&self, rng: &mut impl rand_chacha::rand_core::Rng) -> Draw {
        let u = unit(rng);
        // The first N whose cumulative share exceeds u: never one of zero share. u ≥ the last
        // cumulative share only by rounding; then the last N of positive share.
        let n = self.n_cdf.iter().position(|&c| u < c).unwrap_or_else(|| {
            let last = self.n_cdf[2];
            self.n_cdf.iter().position(|&c| c >= last).unwrap_or(2)
        });
        let cdf = &self.level_cdf[n];
        let v = unit(rng) * cdf.last().map_or(1.0, |l| l.1);
        let at = cdf.partition_point(|&(_, c)| c <= v).min(cdf.len() - 1);
        let hits = cdf[at].0;
        let bucket = self.index.bucket(n + 1, hits);
        let pick = bucket[below(rng, bucket.len() as u64) as usize];
        Draw {
            index: u64::from(pick),
            n_obst: (n + 1) as u8,
            hits: hits as u16,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_weights_follow_the_spec() {
        let w = CrDistribution::parse("mu1-s0.2")
            .unwrap()
            .weights(121)
            .unwrap();
        assert_eq!((w[0], w[121]), (0.0, 0.0));
        let x = 60.0 / 121.0;
        assert!((w[60] - (-(x - 1.0f64).powi(2) / 0.08).exp()).abs() < 1e-15);
        assert!(w[120] > w[119]);
        let u = CrDistribution::parse("uniform")
            .unwrap()
            .weights(121)
            .unwrap();
        assert_eq!(u.iter().sum::<f64>(), 120.0);
        // Bins: (0, 0.2] = hits 1..=24, (0.8, 1) = 97..=120.
        let levels = |s: &str| -> Vec<usize> {
            let w = CrDistribution::parse(s).unwrap().weights(121).unwrap();
            (0..=121).filter(|&k| w[k] > 0.0).collect()
        };
        assert_eq!(levels("bin0-0.2"), (1..=24).collect::<Vec<_>>());
        assert_eq!(levels("bin0.2-0.4"), (25..=48).collect::<Vec<_>>());
        assert_eq!(levels("bin0.4-0.6"), (49..=72).collect::<Vec<_>>());
        assert_eq!(levels("bin0.6-0.8"), (73..=96).collect::<Vec<_>>());
        assert_eq!(levels("bin0.8-1"), (97..=120).collect::<Vec<_>>());
        for name in NAMED {
            let d = CrDistribution::parse(name).unwrap();
            assert_eq!(d.to_string(), name);
        }
    }

    #[test]
    fn custom_and_ratio_parsing() {
        let list = vec!["1"; 120].join(",");
        let d = CrDistribution::parse(&format!("custom:{list}")).unwrap();
        assert_eq!(
            d.weights(121).unwrap(),
            CrDistribution::Uniform.weights(121).unwrap()
        );
        assert!(CrDistribution::parse("custom:1,2")
            .unwrap()
            .weights(121)
            .is_err());
        assert!(CrDistribution::parse("custom:1,-2").is_err());
        assert!(CrDistribution::parse("custom:0,0").is_err());
        // Issue 13: huge weights are relative weights like any others.
        let huge = vec!["1e308"; 120].join(",");
        let d = CrDistribution::parse(&format!("custom:{huge}")).unwrap();
        let w = d.weights(121).unwrap();
        assert_eq!(w, CrDistribution::Uniform.weights(121).unwrap());
        assert!(CrDistribution::parse("gauss").is_err());
        let r = ObstacleRatio::parse("1/2/4").unwrap().shares();
        assert!((r[2] - 4.0 / 7.0).abs() < 1e-15);
        for bad in ["1/2", "1/2/x", "0/0/0", "-1/1/1"] {
            assert!(ObstacleRatio::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn missing_levels_renormalise_and_warn_once() {
        let mut ix = PoolIndex::new(121);
        ix.push(0, 1, 10);
        ix.push(1, 1, 20);
        ix.push(2, 2, 100);
        let cr = CrDistribution::Uniform;
        let s = Sampler::new_quiet(ix.clone(), &cr, &ObstacleRatio([1.0, 1.0, 1.0]), 3).unwrap();
        // N = 3 dropped, N = 1 over 2 levels, N = 2 over 1.
        assert_eq!(s.warnings().len(), 3, "{:?}", s.warnings());
        let t = s.target();
        assert!((t[0][10] - 0.25).abs() < 1e-12 && (t[1][100] - 0.5).abs() < 1e-12);
        assert_eq!(t[2].iter().sum::<f64>(), 0.0);
        let mut s = s;
        for _ in 0..100 {
            let d = s.draw();
            assert!(d.n_obst < 3);
            assert!(ix
                .bucket(d.n_obst.into(), d.hits.into())
                .contains(&(d.index as u32)));
        }
        let only3 = ObstacleRatio([0.0, 0.0, 1.0]);
        assert!(matches!(
            Sampler::new_quiet(ix, &cr, &only3, 0),
            Err(SamplerError::NothingToDraw(_))
        ));
    }
}

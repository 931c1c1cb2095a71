//! Validation sets (SPEC §5): a fixed list of scenarios per model, N_obst balanced and CR uniform
//! over the levels, written once to a file that every agent of that model reuses.
//!
//! # Selection
//! - N_obst: `size / 3` each, the remainder to the smallest N first (2000 → 667 / 667 / 666).
//! - CR: the levels 1..cells−1 (0 < CR < 1, i.e. k/121 for k = 1..120); CR = 0 and CR = 1 are
//!   excluded like in every training distribution (CR = 0 never occurs in generated scenarios,
//!   and with CR = 1 no constant maneuver escapes, which measures the plant more than the policy).
//! - Within each N the quota is spread round-robin over the levels that the source holds for that
//!   N, starting at a seeded level, one record per level and pass (water filling): every present
//!   level gets ⌊c/L⌋ or ⌈c/L⌉ records, except that a level with fewer records than that gives
//!   all it has and leaves the rest to the other levels. Records are drawn without replacement inside their (N, level) bucket. With the
//!   SPEC presets the generator cannot reach every level for every N (e.g. the point mass with 3
//!   obstacles rarely goes below CR ≈ 0.6), so "uniform over the levels" means uniform over the
//!   levels that occur, exactly as the sampler renormalises `uniform`.
//! - The selected records are shuffled (seeded), so any prefix is a representative subset.
//!
//! The source is a pool file, or candidates generated on the fly ([`generated`]: the generator
//! with the validation seed, batch after batch, until every N has enough records with
//! 0 < CR < 1), useful for tests and for the KVLCC2, whose pools are expensive. The selection stream is ChaCha8 stream 2⁶⁴ − 1 of the seed, which
//! no candidate record uses.
//!
//! A written set is loaded with [`ScenarioSet::open`](super::set::ScenarioSet::open) and
//! [`Expect::validation`](super::set::Expect::validation), like every scenario file evaluated.

use super::format::{new_header, FileKind, FormatError, Header, Record};
use super::generator::Generator;
use super::pool::{write_scenario_file, ScenarioFile};
use super::rng::{below, stream};
use super::sampler::PoolIndex;
use crate::model::ModelKind;
use crate::with_model;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::path::Path;
use veer_core::preset::RiskProfile;
use veer_core::risk::Grid;

/// The paper's validation-set size.
pub const DEFAULT_SIZE: usize = 2000;

/// The ChaCha8 stream of the selection.
const SELECTION_STREAM: u64 = u64::MAX;

/// Errors of building a validation set (loading one: [`super::set::ScenarioSet::open`]).
#[derive(Debug, thiserror::Error)]
pub enum ValidationError {
    /// The source holds too few records with `n` obstacles and 0 < CR < 1.
    #[error("the source has only {available} distinct records with N_obst = {n} and 0 < CR < 1, {needed} are needed (use a larger pool, or without a pool a larger --max-candidates)")]
    NotEnough {
        /// N_obst.
        n: usize,
        /// Records needed.
        needed: usize,
        /// Records available.
        available: usize,
    },
    /// A size of 0: a set without scenarios has no success ratio.
    #[error("--size 0: a validation set needs at least one scenario")]
    ZeroSize,
    /// A file problem.
    #[error(transparent)]
    Format(#[from] FormatError),
}

/// Records per N_obst for `size`: `size / 3` each, the remainder to N = 1 first.
pub fn n_quotas(size: usize) -> [usize; 3] {
    std::array::from_fn(|i| size / 3 + usize::from(i < size % 3))
}

/// Chooses `size` records from `index` (module docs); returns their indices, shuffled.
pub fn select(index: &PoolIndex, size: usize, seed: u64) -> Result<Vec<u32>, ValidationError> {
    if size == 0 {
        return Err(ValidationError::ZeroSize);
    }
    let mut rng = stream(seed, SELECTION_STREAM);
    let cells = index.cells() as usize;
    // Grown as records are chosen, never sized by `size` itself: an absurd --size is a
    // `NotEnough` error below, not a capacity overflow.
    let mut chosen = Vec::new();
    for (i, &quota) in n_quotas(size).iter().enumerate() {
        let n = i + 1;
        let levels: Vec<usize> = (1..cells)
            .filter(|&k| !index.bucket(n, k).is_empty())
            .collect();
        let available: usize = levels.iter().map(|&k| index.bucket(n, k).len()).sum();
        if available < quota {
            return Err(ValidationError::NotEnough {
                n,
                needed: quota,
                available,
            });
        }
        if quota == 0 {
            continue;
        }
        // Round-robin from a seeded start over the present levels.
        let mut take = vec![0usize; levels.len()];
        let start = below(&mut rng, levels.len() as u64) as usize;
        let mut left = quota;
        while left > 0 {
            for j in 0..levels.len() {
                let l = (start + j) % levels.len();
                if left > 0 && take[l] < index.bucket(n, levels[l]).len() {
                    take[l] += 1;
                    left -= 1;
                }
            }
        }
        for (l, &k) in levels.iter().enumerate() {
            chosen.extend(pick_distinct(&mut rng, index.bucket(n, k), take[l]));
        }
    }
    shuffle(&mut rng, &mut chosen);
    Ok(chosen)
}

/// `m` distinct elements of `from` (partial Fisher–Yates on a copy).
fn pick_distinct(rng: &mut ChaCha8Rng, from: &[u32], m: usize) -> Vec<u32> {
    let mut v = from.to_vec();
    for i in 0..m.min(v.len()) {
        let j = i + below(rng, (v.len() - i) as u64) as usize;
        v.swap(i, j);
    }
    v.truncate(m);
    v
}

fn shuffle(rng: &mut ChaCha8Rng, v: &mut [u32]) {
    for i in (1..v.len()).rev() {
        let j = below(rng, i as u64 + 1) as usize;
        v.swap(i, j);
    }
}

/// A validation set drawn from a pool file.
pub fn from_pool(
    pool: &ScenarioFile,
    size: usize,
    seed: u64,
) -> Result<Vec<Record>, ValidationError> {
    let index = PoolIndex::build(pool).map_err(|e| match e {
        super::sampler::SamplerError::Format(f) => ValidationError::Format(f),
        other => ValidationError::Format(FormatError::BadRecord {
            index: 0,
            reason: other.to_string(),
        }),
    })?;
    select(&index, size, seed)?
        .into_iter()
        .map(|i| pool.record(u64::from(i)).map_err(Into::into))
        .collect()
}

/// Candidates generated per batch by [`generated`].
pub const BATCH: u64 = 1 << 16;

/// A validation set chosen among records generated on the fly from `seed` (module docs):
/// records 0, 1, 2, … of the generator, in batches of [`BATCH`] (in parallel), keeping those with
/// 0 < CR < 1, until every N_obst has at least `oversample` × its quota of them, or `max`
/// candidates were generated (then [`ValidationError::NotEnough`] if a quota cannot be met).
/// The stopping point depends only on the arguments, so the set is reproducible.
pub fn generated(
    model: ModelKind,
    profile: RiskProfile,
    grid: Grid,
    size: usize,
    seed: u64,
    oversample: f64,
    max: u64,
) -> Result<Vec<Record>, ValidationError> {
    generated_counted(model, profile, grid, size, seed, oversample, max).map(|(r, _)| r)
}

/// [`generated`], also returning how many candidates were generated.
pub fn generated_counted(
    model: ModelKind,
    profile: RiskProfile,
    grid: Grid,
    size: usize,
    seed: u64,
    oversample: f64,
    max: u64,
) -> Result<(Vec<Record>, u64), ValidationError> {
    if size == 0 {
        return Err(ValidationError::ZeroSize);
    }
    let cells = grid.cells();
    let quotas = n_quotas(size);
    let want: [usize; 3] = quotas.map(|q| (q as f64 * oversample.max(1.0)).ceil() as usize);
    let mut kept: Vec<Record> = Vec::new();
    let mut per_n = [0usize; 3];
    let mut next = 0u64;
    with_model!(model, profile, |m| {
        let g = Generator::new(m, grid, seed);
        while next < max && (0..3).any(|i| per_n[i] < want[i]) {
            let end = max.min(next + BATCH);
            let batch: Vec<Record> = (next..end)
                .into_par_iter()
                .map(|i| g.record(i))
                .filter(|r| r.hits > 0 && u32::from(r.hits) < cells)
                .collect();
            for r in batch {
                per_n[usize::from(r.n_obst) - 1] += 1;
                kept.push(r);
            }
            next = end;
        }
    });
    let mut index = PoolIndex::new(cells);
    for (i, r) in kept.iter().enumerate() {
        index.push(i as u32, r.n_obst, r.hits);
    }
    let records = select(&index, size, seed)?
        .into_iter()
        .map(|i| kept[i as usize])
        .collect();
    Ok((records, next))
}

/// The header of a validation file.
pub fn header(
    model: ModelKind,
    profile: RiskProfile,
    grid: Grid,
    seed: u64,
    count: usize,
) -> Header {
    new_header(
        FileKind::Validation,
        model,
        profile,
        grid,
        seed,
        count as u64,
    )
}

/// Writes a validation file (temp file + rename).
pub fn write(
    path: &Path,
    model: ModelKind,
    profile: RiskProfile,
    grid: Grid,
    seed: u64,
    records: &[Record],
) -> Result<(), FormatError> {
    let h = header(model, profile, grid, seed, records.len());
    write_scenario_file(path, &h, records)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_absurd_size_is_not_enough_not_a_panic() {
        let mut ix = PoolIndex::new(121);
        for id in 0..30 {
            ix.push(id, (id % 3 + 1) as u8, 60);
        }
        assert!(matches!(
            select(&ix, usize::MAX, 1),
            Err(ValidationError::NotEnough { n: 1, .. })
        ));
    }

    #[test]
    fn quotas_balance_n() {
        assert_eq!(n_quotas(2000), [667, 667, 666]);
        assert_eq!(n_quotas(3), [1, 1, 1]);
        assert_eq!(n_quotas(4), [2, 1, 1]);
    }

    #[test]
    fn selection_spreads_over_present_levels() {
        let mut ix = PoolIndex::new(121);
        let mut id = 0;
        // N = 1: levels 1..=120, 10 each; N = 2: levels 60..=120, 10 each; N = 3: levels 100 and
        // 110 with 1 record each, 150 at 120.
        for k in 1..=120u16 {
            for _ in 0..10 {
                ix.push(id, 1, k);
                id += 1;
                if k >= 60 {
                    ix.push(id, 2, k);
                    id += 1;
                }
            }
        }
        for (k, m) in [(100u16, 1), (110, 1), (120, 150)] {
            for _ in 0..m {
                ix.push(id, 3, k);
                id += 1;
            }
        }
        ix.push(id, 1, 121); // CR = 1: never chosen
        let sel = select(&ix, 300, 1).unwrap();
        assert_eq!(sel.len(), 300);
        let mut seen = std::collections::HashSet::new();
        assert!(sel.iter().all(|i| seen.insert(*i)), "distinct");
        assert!(!sel.contains(&id));
        let level_of = |i: u32| {
            (1..=3)
                .flat_map(|n| (0..=121).map(move |k| (n, k)))
                .find(|&(n, k)| ix.bucket(n, k).contains(&i))
                .unwrap()
        };
        let mut per = std::collections::HashMap::new();
        for &i in &sel {
            *per.entry(level_of(i)).or_insert(0) += 1;
        }
        // N = 1: 100 over 120 levels → 0 or 1 each; N = 2: 100 over 61 → 1 or 2; N = 3: 1, 1, 98.
        assert!((1..=120).all(|k| per.get(&(1, k)).copied().unwrap_or(0) <= 1));
        assert!((60..=120).all(|k| (1..=2).contains(&per[&(2, k)])));
        assert_eq!((per[&(3, 100)], per[&(3, 110)], per[&(3, 120)]), (1, 1, 98));
        assert_eq!(sel, select(&ix, 300, 1).unwrap());
        assert_ne!(sel, select(&ix, 300, 2).unwrap());
        assert!(matches!(
            select(&ix, 3000, 1),
            Err(ValidationError::NotEnough { n: 2, .. })
        ));
    }
}

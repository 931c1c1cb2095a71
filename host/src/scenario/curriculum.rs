//! An adaptive CR curriculum (veer's addition beyond the paper; off unless a run asks for it).
//!
//! The paper fixes the training distribution before training: a CR distribution × an obstacle
//! ratio ([`Sampler`]). The curriculum keeps that distribution for a share ρ (`mix`) of the
//! episodes and draws the others where the agent currently fails, as prioritized level replay
//! (Jiang et al. 2021) does for procedurally generated levels: the 15 cells (N_obst ∈ 1..=3) ×
//! (the five CR bins of [`crate::eval::CR_BINS`]) are drawn in proportion to each cell's failure
//! rate, a level uniformly among the cell's levels present in the pool, a record uniformly from
//! its bucket.
//!
//! # Failure rates
//! Each cell's rate f is an exponential moving average of the collision indicator over the
//! training episodes played in it, f ← f + α (collided − f) (`rate`); it starts at 1, so each
//! cell is tried before the averages say anything. Only finished episodes count (an episode cut
//! by the step budget is played again on resume). A cell the agent masters keeps the base
//! distribution's share ρ of its weight and nothing more, so no cell is forgotten.
//!
//! # Determinism
//! Episode e's draw is a pure function of (seed, e, the rates), from ChaCha8 stream e of the
//! seed, like [`Sampler::draw_at`]: the rates are the whole state, serialised with the training
//! loop's checkpoint, so a resumed run draws the same episodes. The first uniform of the stream
//! chooses the branch, so even ρ = 1 draws other episodes than the plain sampler (the same
//! distribution).

use super::rng::{below, stream, unit};
use super::sampler::{Draw, Sampler};
use crate::eval::{cr_bin, CR_BINS};
use serde::{Deserialize, Serialize};

/// The CR bins per N_obst.
const BINS: usize = CR_BINS.len();

/// The curriculum's two settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurriculumConfig {
    /// ρ: the share of episodes drawn from the run's CR distribution × obstacle ratio, in [0, 1];
    /// the rest are drawn by failure rate.
    pub mix: f64,
    /// α: the step of each cell's moving average per episode in it, in (0, 1] (≈ 1/α episodes
    /// of memory).
    pub rate: f64,
}

impl CurriculumConfig {
    /// Checks both settings' domains; the error names the bad one.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.mix.is_finite() && (0.0..=1.0).contains(&self.mix)) {
            return Err(format!("curriculum.mix = {} must be in [0, 1]", self.mix));
        }
        if !(self.rate.is_finite() && self.rate > 0.0 && self.rate <= 1.0) {
            return Err(format!("curriculum.rate = {} must be in (0, 1]", self.rate));
        }
        Ok(())
    }
}

/// The curriculum's state: per (N_obst, CR bin), the failure rate and the episodes played.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Curriculum {
    /// `failure[n − 1][bin]`, in [0, 1].
    pub failure: [[f64; BINS]; 3],
    /// `episodes[n − 1][bin]`: finished training episodes drawn in the cell (by either branch).
    pub episodes: [[u64; BINS]; 3],
}

impl Default for Curriculum {
    fn default() -> Self {
        Curriculum {
            failure: [[1.0; BINS]; 3],
            episodes: [[0; BINS]; 3],
        }
    }
}

/// A pool as the curriculum draws from it: its sampler, and the levels (hits) the pool holds
/// per (N_obst, CR bin), found once (a run's pool does not change).
#[derive(Debug)]
pub struct CurriculumPool<'a> {
    sampler: &'a Sampler,
    levels: [[Vec<u16>; BINS]; 3],
}

impl<'a> CurriculumPool<'a> {
    /// The curriculum's view of `sampler`'s pool.
    pub fn new(sampler: &'a Sampler) -> Self {
        let index = sampler.index();
        let cells = index.cells();
        let mut levels: [[Vec<u16>; BINS]; 3] = Default::default();
        for (n, row) in levels.iter_mut().enumerate() {
            for hits in 0..=u16::try_from(cells).unwrap_or(u16::MAX) {
                if !index.bucket(n + 1, usize::from(hits)).is_empty() {
                    row[cr_bin(hits, cells)].push(hits);
                }
            }
        }
        CurriculumPool { sampler, levels }
    }

    /// The cells of the pool's CR grid (what [`Curriculum::observe`] bins a draw's hits by).
    pub fn cells(&self) -> u32 {
        self.sampler.index().cells()
    }
}

impl Curriculum {
    /// Episode `e`'s draw under `config` over `pool` (module docs).
    pub fn draw_at(
        &self,
        config: &CurriculumConfig,
        pool: &CurriculumPool<'_>,
        seed: u64,
        e: u64,
    ) -> Draw {
        let (sampler, levels) = (pool.sampler, &pool.levels);
        let mut rng = stream(seed, e);
        if unit(&mut rng) < config.mix {
            return sampler.draw_with(&mut rng);
        }
        let index = sampler.index();
        let (weight, total) = self.weights(levels);
        // The rates are in [0, 1] (never NaN), so this is: nothing fails where the pool reaches.
        if total <= 0.0 {
            // Nothing fails anywhere the pool reaches: the base distribution alone.
            return sampler.draw_with(&mut rng);
        }
        let mut u = unit(&mut rng) * total;
        let positive = weight.iter().enumerate().flat_map(|(n, row)| {
            row.iter()
                .enumerate()
                .filter(|(_, &w)| w > 0.0)
                .map(move |(b, &w)| ((n, b), w))
        });
        let mut cell = None;
        for (c, w) in positive {
            // The last cell of positive weight takes what rounding leaves over.
            cell = Some(c);
            if u < w {
                break;
            }
            u -= w;
        }
        let Some((n, b)) = cell else {
            return sampler.draw_with(&mut rng);
        };
        let cell_levels = &levels[n][b];
        let hits = cell_levels[below(&mut rng, cell_levels.len() as u64) as usize];
        let bucket = index.bucket(n + 1, usize::from(hits));
        let pick = bucket[below(&mut rng, bucket.len() as u64) as usize];
        Draw {
            index: u64::from(pick),
            n_obst: (n + 1) as u8,
            hits,
        }
    }

    /// Counts a finished training episode of `draw` (on a grid of `cells`) that collided or not.
    /// A draw outside the cells (N_obst not 1–3) is ignored.
    pub fn observe(&mut self, config: &CurriculumConfig, draw: Draw, cells: u32, collided: bool) {
        let (n, b) = (
            usize::from(draw.n_obst).wrapping_sub(1),
            cr_bin(draw.hits, cells),
        );
        if let (Some(f), Some(count)) = (
            self.failure.get_mut(n).map(|r| &mut r[b]),
            self.episodes.get_mut(n).map(|r| &mut r[b]),
        ) {
            *f += config.rate * (f64::from(u8::from(collided)) - *f);
            *count += 1;
        }
    }

    /// The probability of each cell under `config` and the current rates, over `pool`:
    /// `[n − 1][bin]`, summing to 1 (what the next draws follow; for reports).
    pub fn shares(&self, config: &CurriculumConfig, pool: &CurriculumPool<'_>) -> [[f64; BINS]; 3] {
        let (sampler, cells) = (pool.sampler, pool.cells());
        let mut base = [[0.0; BINS]; 3];
        for (n, row) in sampler.target().iter().enumerate() {
            for (hits, &p) in row.iter().enumerate() {
                base[n][cr_bin(hits as u16, cells)] += p;
            }
        }
        let (weight, total) = self.weights(&pool.levels);
        if total <= 0.0 {
            return base;
        }
        std::array::from_fn(|n| {
            std::array::from_fn(|b| {
                config.mix * base[n][b] + (1.0 - config.mix) * weight[n][b] / total
            })
        })
    }

    /// The cells' weights in the failure branch (the failure rate where the pool has a level,
    /// else 0) and their sum.
    fn weights(&self, levels: &[[Vec<u16>; BINS]; 3]) -> ([[f64; BINS]; 3], f64) {
        let w: [[f64; BINS]; 3] = std::array::from_fn(|n| {
            std::array::from_fn(|b| {
                if levels[n][b].is_empty() {
                    0.0
                } else {
                    self.failure[n][b]
                }
            })
        });
        let total = w.iter().flatten().sum();
        (w, total)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::sampler::{CrDistribution, ObstacleRatio, PoolIndex};

    /// An index of 121 cells with one record per (N, hits) for every level, record ids
    /// n·1000 + hits.
    fn full_index() -> PoolIndex {
        let mut ix = PoolIndex::new(121);
        for n in 1..=3u8 {
            for h in 0..=121u16 {
                ix.push(u32::from(n) * 1000 + u32::from(h), n, h);
            }
        }
        ix
    }

    fn sampler(ix: PoolIndex) -> Sampler {
        let cr = CrDistribution::parse("uniform").unwrap();
        let ratio = ObstacleRatio::parse("1/2/4").unwrap();
        Sampler::new_quiet(ix, &cr, &ratio, 3).unwrap()
    }

    /// Frequencies of the cells over `draws` episodes.
    fn frequencies(
        c: &Curriculum,
        cfg: &CurriculumConfig,
        s: &Sampler,
        draws: u64,
    ) -> [[f64; BINS]; 3] {
        let pool = CurriculumPool::new(s);
        let mut f = [[0.0; BINS]; 3];
        for e in 0..draws {
            let d = c.draw_at(cfg, &pool, 11, e);
            // The draw's record is the one of its cell (the index's ids encode N and hits).
            assert_eq!(d.index, u64::from(d.n_obst) * 1000 + u64::from(d.hits));
            f[usize::from(d.n_obst) - 1][cr_bin(d.hits, 121)] += 1.0 / draws as f64;
        }
        f
    }

    #[test]
    fn draws_follow_the_shares_it_reports() {
        let s = sampler(full_index());
        let cfg = CurriculumConfig {
            mix: 0.3,
            rate: 0.05,
        };
        // Rates as a run might leave them: N = 1 mastered, N = 3 high CR failing.
        let c = Curriculum {
            failure: [
                [0.0, 0.0, 0.0, 0.05, 0.1],
                [0.0, 0.02, 0.05, 0.1, 0.2],
                [0.01, 0.05, 0.1, 0.3, 0.5],
            ],
            ..Curriculum::default()
        };
        let shares = c.shares(&cfg, &CurriculumPool::new(&s));
        let total: f64 = shares.iter().flatten().sum();
        assert!((total - 1.0).abs() < 1e-12, "{total}");
        // By hand: uniform over k = 1..=120 puts 24 levels (k ≥ 97) in (0.8, 1], N = 3 has 4/7
        // of the ratio; the rates sum to 1.48.
        let by_hand = 0.3 * (4.0 / 7.0) * (24.0 / 120.0) + 0.7 * 0.5 / 1.48;
        assert!(
            (shares[2][4] - by_hand).abs() < 1e-12,
            "{} vs {by_hand}",
            shares[2][4]
        );
        let draws = 200_000;
        let f = frequencies(&c, &cfg, &s, draws);
        for n in 0..3 {
            for b in 0..BINS {
                let p = shares[n][b];
                let sd = (p * (1.0 - p) / draws as f64).sqrt();
                assert!(
                    (f[n][b] - p).abs() < 5.0 * sd + 1e-9,
                    "cell ({n}, {b}): {} vs {p}",
                    f[n][b]
                );
            }
        }
        // The failing cell gets more than the base distribution gave it, a mastered one less.
        let base = Curriculum::default().shares(
            &CurriculumConfig {
                mix: 1.0,
                rate: 0.05,
            },
            &CurriculumPool::new(&s),
        );
        assert!(shares[2][4] > 1.5 * base[2][4]);
        assert!(shares[0][0] < base[0][0]);
    }

    #[test]
    fn mix_one_is_the_base_distribution_and_fresh_rates_spread_evenly() {
        let s = sampler(full_index());
        let pool = CurriculumPool::new(&s);
        let base = s.target();
        let all_base = Curriculum::default().shares(
            &CurriculumConfig {
                mix: 1.0,
                rate: 0.1,
            },
            &pool,
        );
        for n in 0..3 {
            let by_bin: f64 = base[n].iter().sum();
            assert!((all_base[n].iter().sum::<f64>() - by_bin).abs() < 1e-12);
        }
        // ρ = 0 with every rate at its start of 1: each of the 15 cells equally often.
        let uniform = Curriculum::default().shares(
            &CurriculumConfig {
                mix: 0.0,
                rate: 0.1,
            },
            &pool,
        );
        assert!(uniform
            .iter()
            .flatten()
            .all(|&p| (p - 1.0 / 15.0).abs() < 1e-12));
    }

    #[test]
    fn cells_missing_from_the_pool_are_never_drawn() {
        let mut ix = PoolIndex::new(121);
        for h in [0u16, 30, 60, 121] {
            ix.push(u32::from(h) + 3000, 3, h);
        }
        ix.push(1000 + 100, 1, 100);
        let s = sampler(ix);
        let cfg = CurriculumConfig {
            mix: 0.0,
            rate: 0.1,
        };
        let c = Curriculum::default();
        let pool = CurriculumPool::new(&s);
        for e in 0..2000 {
            let d = c.draw_at(&cfg, &pool, 5, e);
            assert!(d.index == 1100 || (3000..=3121).contains(&d.index), "{d:?}");
            assert!(s
                .index()
                .bucket(usize::from(d.n_obst), usize::from(d.hits))
                .contains(&(d.index as u32)));
        }
    }

    #[test]
    fn rates_move_towards_the_outcomes_and_draws_are_reproducible() {
        let cfg = CurriculumConfig {
            mix: 0.5,
            rate: 0.25,
        };
        let mut c = Curriculum::default();
        let d = Draw {
            index: 0,
            n_obst: 2,
            hits: 121,
        };
        c.observe(&cfg, d, 121, false);
        c.observe(&cfg, d, 121, false);
        assert_eq!(c.failure[1][4], 0.5625);
        c.observe(&cfg, d, 121, true);
        assert_eq!(c.failure[1][4], 0.5625 + 0.25 * (1.0 - 0.5625));
        assert_eq!(c.episodes[1][4], 3);
        // Out of range: ignored, no panic.
        c.observe(
            &cfg,
            Draw {
                index: 0,
                n_obst: 0,
                hits: 5,
            },
            121,
            true,
        );
        c.observe(
            &cfg,
            Draw {
                index: 0,
                n_obst: 9,
                hits: 5,
            },
            121,
            true,
        );
        assert_eq!(c.episodes.iter().flatten().sum::<u64>(), 3);
        // The state round-trips through the checkpoint's JSON, and the draws with it.
        let back: Curriculum = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
        let s = sampler(full_index());
        let pool = CurriculumPool::new(&s);
        for e in 0..100 {
            assert_eq!(
                c.draw_at(&cfg, &pool, 9, e),
                back.draw_at(&cfg, &pool, 9, e)
            );
        }
    }

    #[test]
    fn settings_out_of_range_are_refused() {
        for (mix, rate) in [
            (-0.1, 0.1),
            (1.1, 0.1),
            (f64::NAN, 0.1),
            (0.5, 0.0),
            (0.5, 1.5),
            (0.5, f64::INFINITY),
        ] {
            assert!(
                CurriculumConfig { mix, rate }.validate().is_err(),
                "{mix} {rate}"
            );
        }
        assert!(CurriculumConfig {
            mix: 0.0,
            rate: 1.0
        }
        .validate()
        .is_ok());
    }
}

//! The random baseline box (SPEC §7, paper section Baseline agent): a seeded sampler of initial
//! box situations feeding `veer_core::baseline::BoxEpisode` (which owns the wrap-around and the
//! rewards), and the CR statistics of those situations (`veer-train baseline-stats`).
//!
//! Situation i is a pure function of (seed, i), drawn from ChaCha8 stream i in this order:
//! u₀ ~ U[preset.u0], r₀ ~ U[preset.r0] (agent at the origin, heading 0, v = 0); then for each of
//! the `rules.obstacles` obstacles: a position uniform in the box [−edge/2, edge/2)² centred on
//! the agent, redrawn until it overlaps nothing placed so far (no collision by the profile's
//! `Preset::collides` with the agent nor with any earlier obstacle), then heading
//! U[0, 2π) and speed U[preset.obstacle_speed].

use rayon::prelude::*;
use std::fmt::Write as _;
use veer_core::baseline::{BoxEpisode, BoxRules};
use veer_core::dynamics::Dynamics;
use veer_core::obstacle::Obstacle;
use veer_core::preset::{Preset, RiskProfile};
use veer_core::risk::{assess, Encounter, Grid};
use veer_core::state::State;
use veer_host::model::ModelKind;
use veer_host::scenario::rng::{stream, uniform, unit};
use veer_host::with_model;

/// Position draws per obstacle before giving up (the box is too small for the obstacles).
pub const MAX_PLACEMENT_TRIES: u32 = 10_000;

/// Errors of the box sampler.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum BoxError {
    /// The obstacles cannot be placed without overlap.
    #[error("cannot place {obstacles} obstacles without overlap in a box of edge {edge} m with R_coll {r_coll} m")]
    NoRoom {
        /// Obstacles.
        obstacles: usize,
        /// Box edge, m.
        edge: f32,
        /// Collision radius, m.
        r_coll: f32,
    },
    /// veer-core rejected the situation.
    #[error("{0}")]
    Core(#[from] veer_core::Error),
}

/// An initial box situation.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSituation {
    /// The agent: origin, heading 0, (u₀, 0, r₀).
    pub agent: State,
    /// The obstacles at t = 0, inside the box.
    pub obstacles: Vec<Obstacle>,
}

/// Seeded sampler of box situations for one preset.
#[derive(Debug, Clone)]
pub struct BoxSampler {
    preset: Preset,
    rules: BoxRules,
    seed: u64,
}

impl BoxSampler {
    /// A sampler for `preset` (ranges, R_coll) and `rules` (edge, obstacle count).
    pub fn new(preset: Preset, rules: BoxRules, seed: u64) -> Self {
        BoxSampler {
            preset,
            rules,
            seed,
        }
    }

    /// The rules.
    pub fn rules(&self) -> &BoxRules {
        &self.rules
    }

    /// Situation `index` (module docs).
    pub fn situation(&self, index: u64) -> Result<BoxSituation, BoxError> {
        let p = &self.preset;
        let mut rng = stream(self.seed, index);
        let u0 = uniform(&mut rng, p.u0.lo, p.u0.hi);
        let r0 = uniform(&mut rng, p.r0.lo, p.r0.hi);
        let agent = State::new(0.0, 0.0, 0.0, u0, 0.0, r0);
        let half = 0.5 * f64::from(self.rules.edge);
        // No initial overlap: by the episode's own collision test, with the agent and between
        // obstacles.
        let clear = |x: f32, y: f32, placed: &[Obstacle]| {
            !p.collides(x, y) && placed.iter().all(|o| !p.collides(o.x - x, o.y - y))
        };
        let mut obstacles: Vec<Obstacle> = Vec::with_capacity(self.rules.obstacles);
        for _ in 0..self.rules.obstacles {
            let mut tries = 0;
            let (x, y) = loop {
                let x = (-half + 2.0 * half * unit(&mut rng)) as f32;
                let y = (-half + 2.0 * half * unit(&mut rng)) as f32;
                if clear(x, y, &obstacles) {
                    break (x, y);
                }
                tries += 1;
                if tries >= MAX_PLACEMENT_TRIES {
                    return Err(BoxError::NoRoom {
                        obstacles: self.rules.obstacles,
                        edge: self.rules.edge,
                        r_coll: p.r_coll,
                    });
                }
            };
            let psi = (std::f64::consts::TAU * unit(&mut rng)) as f32;
            let speed = uniform(&mut rng, p.obstacle_speed.lo, p.obstacle_speed.hi).max(0.0);
            obstacles.push(Obstacle { x, y, psi, speed });
        }
        Ok(BoxSituation { agent, obstacles })
    }

    /// A box episode of `model` starting from situation `index`.
    pub fn episode<D: Dynamics>(&self, model: D, index: u64) -> Result<BoxEpisode<D>, BoxError> {
        let s = self.situation(index)?;
        Ok(BoxEpisode::new(model, self.rules, s.agent, &s.obstacles)?)
    }
}

/// CR statistics of box situations.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxStats {
    /// Grid cells.
    pub cells: u32,
    /// Obstacles per situation.
    pub obstacles: usize,
    /// `counts[hits][threatening]`: situations by hits (0..=cells) and threatening obstacles.
    pub counts: Vec<Vec<u64>>,
}

impl BoxStats {
    fn new(cells: u32, obstacles: usize) -> Self {
        BoxStats {
            cells,
            obstacles,
            counts: vec![vec![0; obstacles + 1]; cells as usize + 1],
        }
    }

    fn merge(mut self, other: BoxStats) -> Self {
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        self
    }

    /// All situations.
    pub fn total(&self) -> u64 {
        self.counts.iter().flatten().sum()
    }

    /// Situations at `hits`.
    pub fn at(&self, hits: usize) -> u64 {
        self.counts[hits].iter().sum()
    }

    /// Share of CR = 0.
    pub fn share_cr0(&self) -> f64 {
        self.at(0) as f64 / self.total().max(1) as f64
    }

    /// Share of CR = 1.
    pub fn share_cr1(&self) -> f64 {
        self.at(self.cells as usize) as f64 / self.total().max(1) as f64
    }

    /// Situations with 0 < CR < 1 by number of threatening obstacles.
    pub fn inner_by_threat(&self) -> Vec<u64> {
        let mut v = vec![0; self.obstacles + 1];
        for row in &self.counts[1..self.cells as usize] {
            for (x, y) in v.iter_mut().zip(row) {
                *x += y;
            }
        }
        v
    }

    /// The table: shares of CR = 0 and 1, then 0 < CR < 1 in ten CR bins by threatening count.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let t = self.total();
        let pct = |x: u64| 100.0 * x as f64 / t.max(1) as f64;
        let _ = writeln!(s, "situations: {t}");
        let _ = writeln!(
            s,
            "CR = 0:     {:>8} ({:.2} %)",
            self.at(0),
            pct(self.at(0))
        );
        let c1 = self.at(self.cells as usize);
        let _ = writeln!(s, "CR = 1:     {c1:>8} ({:.2} %)", pct(c1));
        let inner = self.inner_by_threat();
        let n_inner: u64 = inner.iter().sum();
        let _ = writeln!(s, "0 < CR < 1: {n_inner:>8} ({:.2} %)", pct(n_inner));
        let _ = writeln!(s);
        let _ = write!(s, "{:>12}", "CR bin");
        for k in 1..=self.obstacles {
            let _ = write!(s, " {:>9}", format!("{k} threat"));
        }
        let _ = writeln!(s, " {:>9}", "all");
        let cells = self.cells as usize;
        for b in 0..10 {
            let (lo, hi) = (b as f64 / 10.0, (b + 1) as f64 / 10.0);
            let mut row = vec![0u64; self.obstacles + 1];
            for k in 1..cells {
                let cr = k as f64 / cells as f64;
                if cr > lo && (cr <= hi || b == 9) {
                    for (x, y) in row.iter_mut().zip(&self.counts[k]) {
                        *x += y;
                    }
                }
            }
            let _ = write!(
                s,
                "{:>12}",
                format!("({lo:.1},{hi:.1}{}", if b == 9 { ")" } else { "]" })
            );
            for x in &row[1..] {
                let _ = write!(s, " {x:>9}");
            }
            let _ = writeln!(s, " {:>9}", row.iter().sum::<u64>());
        }
        let _ = write!(s, "{:>12}", "share %");
        for x in &inner[1..] {
            let _ = write!(s, " {:>9.2}", 100.0 * *x as f64 / n_inner.max(1) as f64);
        }
        let _ = writeln!(s, " {:>9.2}", 100.0);
        s
    }

    /// A PNG histogram of 0 < CR < 1 by level, stacked and coloured by threatening obstacles.
    pub fn render_png(
        &self,
        path: &std::path::Path,
        title: &str,
    ) -> Result<(), veer_host::plot::PlotError> {
        use veer_host::plot::{Series, StackedBars, PALETTE};
        let cells = self.cells as usize;
        let w = 1.0 / cells as f64;
        StackedBars {
            title: format!(
                "{title}: CR = 0 {:.1} %, CR = 1 {:.1} % (not drawn)",
                100.0 * self.share_cr0(),
                100.0 * self.share_cr1()
            ),
            x_label: "collision risk CR (0 < CR < 1)".into(),
            y_label: "situations".into(),
            x0: 0.5 * w,
            width: w,
            series: (1..=self.obstacles)
                .map(|k| Series {
                    label: format!("{k} threatening"),
                    values: (1..cells).map(|h| self.counts[h][k] as f64).collect(),
                    color: PALETTE[(k - 1) % PALETTE.len()],
                })
                .collect(),
            legend_left: false,
        }
        .render(path, (1000, 560))
    }
}

/// CR and threatening obstacles (`veer_core::risk::assess` over all obstacles) of situations
/// 0..samples, in parallel on the current rayon pool.
pub fn box_stats(
    model: ModelKind,
    profile: RiskProfile,
    rules: BoxRules,
    grid: Grid,
    samples: u64,
    seed: u64,
) -> Result<BoxStats, BoxError> {
    with_model!(model, profile, |m| stats_with(
        m, rules, grid, samples, seed
    ))
}

fn stats_with<D: Dynamics + Sync>(
    model: D,
    rules: BoxRules,
    grid: Grid,
    samples: u64,
    seed: u64,
) -> Result<BoxStats, BoxError> {
    let sampler = BoxSampler::new(*model.preset(), rules, seed);
    let (cells, n) = (grid.cells(), rules.obstacles);
    (0..samples)
        .into_par_iter()
        .try_fold(
            || BoxStats::new(cells, n),
            |mut acc, i| {
                let s = sampler.situation(i)?;
                let a = assess(&model, &Encounter::new(&s.agent, &s.obstacles)?, &grid);
                let threat = (a.threatening_count() as usize).min(n);
                acc.counts[a.risk.hits as usize][threat] += 1;
                Ok(acc)
            },
        )
        .try_reduce(|| BoxStats::new(cells, n), |a, b| Ok(a.merge(b)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn situations_are_seeded_inside_the_box_and_overlap_free() {
        for kind in ModelKind::ALL {
            for profile in RiskProfile::ALL {
                situations_under(kind, profile);
            }
        }
    }

    /// Every model's own box (`BoxRules::for_preset`: 35 m for the point mass, 70 m for the
    /// robot, 3.5 km for the ship) holds its 5 obstacles without overlap.
    fn situations_under(kind: ModelKind, profile: RiskProfile) {
        let mut preset = kind.preset();
        preset.profile = profile;
        // Nothing within the profile's collision distance: R_coll (authors), 2·R_coll
        // (paper-text).
        let clear = preset.collision_distance();
        let rules = BoxRules::for_preset(&preset);
        let half = 0.5 * rules.edge;
        let s = BoxSampler::new(preset, rules, 3);
        for i in 0..500 {
            let a = s.situation(i).unwrap_or_else(|e| panic!("{kind} {i}: {e}"));
            assert_eq!(a, s.situation(i).unwrap());
            assert!(preset.u0.contains(a.agent.twist.u) && preset.r0.contains(a.agent.twist.r));
            assert_eq!(a.obstacles.len(), 5);
            for (j, o) in a.obstacles.iter().enumerate() {
                assert!(o.x.abs() <= half && o.y.abs() <= half, "{kind} {i}");
                assert!(o.x.hypot(o.y) >= clear, "{kind} {i}");
                assert!(preset.obstacle_speed.contains(o.speed));
                for p in &a.obstacles[..j] {
                    assert!((o.x - p.x).hypot(o.y - p.y) >= clear, "{kind} {i}");
                }
            }
        }
        assert_ne!(s.situation(0).unwrap(), s.situation(1).unwrap());
        // Feeds veer-core's episode.
        with_model!(kind, profile, |m| {
            let mut ep = s.episode(m, 7).unwrap();
            let t = ep.step(veer_core::state::Action::ZERO).unwrap();
            assert!(t.reward == 0.01 || t.reward == -1.0, "{kind}");
        });
        let tiny = BoxRules { edge: 5.0, ..rules };
        assert!(matches!(
            BoxSampler::new(preset, tiny, 0).situation(0),
            Err(BoxError::NoRoom { .. })
        ));
    }

    #[test]
    fn the_point_mass_box_cannot_hold_the_ships_obstacles() {
        // The regression behind `BoxRules::for_preset`: in the point mass's 35 m box the ship's
        // 5 discs of 300 m do not fit.
        let ship = ModelKind::Kvlcc2.preset();
        assert!(matches!(
            BoxSampler::new(ship, BoxRules::default(), 1).situation(0),
            Err(BoxError::NoRoom { .. })
        ));
    }

    #[test]
    fn stats_count_every_situation_independently_of_threads() {
        let rules = BoxRules::default();
        let stats = || {
            let (m, p) = (ModelKind::PointMass, RiskProfile::Authors);
            box_stats(m, p, rules, Grid::default(), 300, 1).unwrap()
        };
        let a = stats();
        assert_eq!(a.total(), 300);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let b = one.install(stats);
        assert_eq!(a, b);
        // CR = 0 has no threatening obstacle; CR > 0 has at least one.
        assert!(a.counts[0][1..].iter().all(|&c| c == 0));
        assert!(a.counts[1..].iter().all(|row| row[0] == 0));
        assert!(a.table().contains("CR = 0"));
    }
}

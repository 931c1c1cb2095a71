//! The collision-risk metric (paper section CR metric, SPEC §4; after Huang et al. 2020).
//!
//! CR = (1 / N_u N_r) · #{(a_u, a_r) on the grid : holding that action from the initial state, the
//! agent comes within the collision distance of any obstacle}.
//!
//! The grid is N_u × N_r actions equally spaced in [−1, 1] (11 × 11 by default; a 1-point axis
//! holds only a = 0). Each action is rolled out with the agent's own dynamics and step Δt; the
//! collision test ([`Preset::collides`](crate::preset::Preset::collides), the episode's own) runs
//! after every step against the obstacles' exact linear positions at that time. CR therefore
//! takes the values k / (N_u N_r). The model preset's
//! [`RiskProfile`](crate::preset::RiskProfile) sets the rest (SPEC §4):
//! - `authors` (default): collision distance R_coll; a roll-out ends once every obstacle's
//!   distance grew during a step (all receding: the episode's "passed" rule), once
//!   |ψ − ψ₀| > π, or after round(3·t_lim/Δt) steps; a hit in the step that ends it counts.
//! - `paper-text`: collision distance 2·R_coll, round(t_lim/Δt) steps, no early end but a hit.
//!
//! Evaluation: the grid's roll-outs run on 16 SIMD lanes (8 off x86-64) of the model's
//! [`Dynamics::rollout_lanes`]; a lane whose roll-out has ended takes the next action at once.
//! Each cell's result is its own roll-out's, whatever the lane or the order: the CR does not
//! depend on the lane count (tests `core/tests/restarts.rs`).

use crate::dynamics::Dynamics;
use crate::error::Error;
use crate::obstacle::Obstacle;
use crate::scenario::Scenario;
use crate::state::Action;
use crate::state::State;
use heapless::Vec;

/// The action grid: `n_u` × `n_r` points, each ≥ 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Grid {
    n_u: u16,
    n_r: u16,
}

impl Default for Grid {
    /// The paper's 11 × 11.
    fn default() -> Self {
        Grid { n_u: 11, n_r: 11 }
    }
}

impl Grid {
    /// An `n_u` × `n_r` grid; a zero size is [`Error::EmptyGrid`].
    pub fn new(n_u: u16, n_r: u16) -> Result<Self, Error> {
        if n_u == 0 || n_r == 0 {
            return Err(Error::EmptyGrid);
        }
        Ok(Grid { n_u, n_r })
    }

    /// Points along a_u.
    pub fn n_u(&self) -> u16 {
        self.n_u
    }

    /// Points along a_r.
    pub fn n_r(&self) -> u16 {
        self.n_r
    }

    /// Number of grid actions, N_u · N_r.
    pub fn cells(&self) -> u32 {
        u32::from(self.n_u) * u32::from(self.n_r)
    }

    /// The i-th of n values equally spaced in [−1, 1] (0 when n = 1).
    pub fn level(i: u16, n: u16) -> f32 {
        if n <= 1 {
            0.0
        } else {
            -1.0 + 2.0 * f32::from(i) / f32::from(n - 1)
        }
    }

    /// The action of cell (i, j): a_u = level(i, n_u), a_r = level(j, n_r).
    pub fn action(&self, i: u16, j: u16) -> Action {
        // Levels are in [−1, 1] and never NaN, so `new` cannot fail; ZERO is unreachable.
        Action::new(Self::level(i, self.n_u), Self::level(j, self.n_r)).unwrap_or(Action::ZERO)
    }
}

/// A collision-risk result: `hits` of `cells` grid actions collide.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Risk {
    /// Colliding grid actions.
    pub hits: u32,
    /// All grid actions, N_u · N_r.
    pub cells: u32,
}

impl Risk {
    /// CR = hits / cells, in [0, 1].
    pub fn fraction(&self) -> f32 {
        if self.cells == 0 {
            0.0
        } else {
            self.hits as f32 / self.cells as f32
        }
    }
}

/// Rollouts evaluated together by [`Dynamics::rollout_lanes`]: 16 on x86-64 (two AVX2 or one
/// AVX-512 register of f32 per quantity; also faster than 8 in SSE2), 8 elsewhere, where the
/// lanes live on a microcontroller's stack. Every lane's roll-out is its own, so the CR is the
/// same for any width (docs/benchmarks.md, "KVLCC2 collision risk in lanes").
#[cfg(target_arch = "x86_64")]
const LANES: usize = 16;
/// Rollouts evaluated together by [`Dynamics::rollout_lanes`] (16 on x86-64).
#[cfg(not(target_arch = "x86_64"))]
const LANES: usize = 8;

/// Most obstacles one risk evaluation takes (hit masks are `u16`).
pub const MAX_RISK_OBSTACLES: usize = 16;

/// The agent's start and the obstacles' tracks of one risk evaluation, validated.
///
/// A [`Scenario`] holds at most 3 obstacles; an `Encounter` holds up to [`MAX_RISK_OBSTACLES`]
/// (the baseline box has 5), and may hold none (CR = 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Encounter {
    agent: State,
    /// Start point and velocity (x, y, vx, vy) of each obstacle.
    tracks: Vec<(f32, f32, f32, f32), MAX_RISK_OBSTACLES>,
}

impl Encounter {
    /// An encounter; errors on non-finite values, negative speeds or more than
    /// [`MAX_RISK_OBSTACLES`] obstacles.
    pub fn new(agent: &State, obstacles: &[Obstacle]) -> Result<Self, Error> {
        let agent = agent.validated()?;
        let mut tracks = Vec::new();
        for o in obstacles {
            let (vx, vy) = o.validated()?.velocity();
            tracks
                .push((o.x, o.y, vx, vy))
                .map_err(|_| Error::TooManyObstacles {
                    given: obstacles.len(),
                })?;
        }
        Ok(Encounter { agent, tracks })
    }

    /// The encounter of a (valid by construction) scenario.
    pub fn of(scenario: &Scenario) -> Self {
        let mut tracks = Vec::new();
        for o in scenario.obstacles() {
            let (vx, vy) = o.velocity();
            // At most 3 ≤ MAX_RISK_OBSTACLES obstacles: the push cannot fail.
            let _ = tracks.push((o.x, o.y, vx, vy));
        }
        Encounter {
            agent: *scenario.agent(),
            tracks,
        }
    }

    /// Number of obstacles.
    pub fn len(&self) -> usize {
        self.tracks.len()
    }

    /// Whether there is no obstacle.
    pub fn is_empty(&self) -> bool {
        self.tracks.is_empty()
    }
}

/// Rolls out the actions of cells `0..n` (`action(c)`) on `L` lanes and calls `emit(c, m)`
/// once per cell with what its roll-out met: with `EXHAUSTIVE`, the mask of the obstacles it
/// came within the collision distance of (bit k: obstacle k), which finishes a roll-out once
/// every obstacle was met; without, 1 or 0 (collided or not), which finishes it at its first
/// hit (the CR fast path). A roll-out is also finished, under a profile that
/// [`stops_when_clear`](crate::preset::RiskProfile::stops_when_clear), once every obstacle
/// recedes or its heading has turned by more than π, and at the latest after
/// [`Preset::risk_steps`](crate::preset::Preset::risk_steps).
///
/// A lane whose roll-out is finished takes the next cell at once ([`Restarts`](crate::dynamics::Restarts)), so the lanes
/// stay busy until the last cells (the ship's grid: 62 % of the lane steps did useful work when
/// each group of 16 waited for its slowest lane, docs/benchmarks.md). Each lane counts its own
/// steps k and meets the obstacles at its own t = kΔt, so a cell's result depends neither on
/// its lane nor on when it started: the same masks for any `L` and any order. Cells are emitted
/// in the order their roll-outs finish.
///
/// Per-lane state is kept as `u32` arrays (0/1 flags, bit masks) and updated by index loops over
/// fixed-size arrays: this form vectorises, while `bool` arrays made the compiler move every
/// comparison out of the vector registers lane by lane (3-obstacle point-mass CR 81 → 53 µs on
/// one Xeon core, docs/benchmarks.md).
// `i < L`, `bit < 16` and every array has length L or MAX_RISK_OBSTACLES: the indexings cannot
// fail.
#[allow(clippy::indexing_slicing)]
#[inline(always)]
fn roll<D: Dynamics, const L: usize, const EXHAUSTIVE: bool>(
    model: &D,
    enc: &Encounter,
    n: u32,
    action: impl Fn(u32) -> Action,
    mut emit: impl FnMut(u32, u32),
) {
    let p = model.preset();
    let (dt, steps) = (p.dt, p.risk_steps());
    if steps == 0 {
        // No step to take: nothing is met.
        (0..n).for_each(|c| emit(c, 0));
        return;
    }
    if n == 0 || L == 0 {
        return;
    }
    let stops_when_clear = p.profile.stops_when_clear();
    // n ≤ 16 obstacles: the shift stays inside u32.
    let all = (1u32 << enc.tracks.len().min(16)) - 1;
    let done = |h: u32| if EXHAUSTIVE { h == all } else { h != 0 };
    let start = enc.agent.pose;
    // Squared distance of every obstacle from the start (t = 0), and from every lane at its
    // previous step.
    let mut first = [0.0f32; MAX_RISK_OBSTACLES];
    for (d, &(x, y, _, _)) in first.iter_mut().zip(&enc.tracks) {
        let (dx, dy) = (x - start.x, y - start.y);
        *d = dx * dx + dy * dy;
    }
    let mut last = first.map(|d| [d; L]);
    // The cell each lane rolls out; lanes beyond the n-th cell idle from the start (live 0).
    let mut cell: [u32; L] = core::array::from_fn(|l| (l as u32).min(n - 1));
    let mut live: [u32; L] = core::array::from_fn(|l| u32::from((l as u32) < n));
    let mut next = (L as u32).min(n);
    let inputs = cell.map(|c| model.input(action(c)));
    // Each lane's steps since its roll-out began.
    let mut k = [0u32; L];
    // 1 once a lane's roll-out has ended clear (everything receding, or turned by π).
    let mut over = [0u32; L];
    let mut lanes = [0u32; L];
    // `Preset::collides`, hoisted: dx² + dy² against the squared collision distance.
    let limit2 = p.collision_limit_sq();
    model.rollout_lanes(
        &enc.agent,
        &inputs,
        u32::MAX,
        |_, xs, ys, psis, restarts| {
            let mut t = [0.0f32; L];
            for i in 0..L {
                k[i] += 1;
                t[i] = k[i] as f32 * dt;
            }
            if stops_when_clear {
                let mut receding = [1u32; L];
                for (bit, &(x, y, vx, vy)) in enc.tracks.iter().enumerate() {
                    let shift = if EXHAUSTIVE { bit as u32 } else { 0 };
                    let last = &mut last[bit];
                    for i in 0..L {
                        let (ox, oy) = (x + vx * t[i], y + vy * t[i]);
                        let (dx, dy) = (ox - xs[i], oy - ys[i]);
                        let d2 = dx * dx + dy * dy;
                        lanes[i] |= u32::from(d2 < limit2) << shift;
                        receding[i] &= u32::from(d2 > last[i]);
                        last[i] = d2;
                    }
                }
                for i in 0..L {
                    let turned =
                        u32::from(libm::fabsf(psis[i] - start.psi) > core::f32::consts::PI);
                    over[i] |= receding[i] | turned;
                }
            } else {
                for (bit, &(x, y, vx, vy)) in enc.tracks.iter().enumerate() {
                    let shift = if EXHAUSTIVE { bit as u32 } else { 0 };
                    for i in 0..L {
                        let (ox, oy) = (x + vx * t[i], y + vy * t[i]);
                        let (dx, dy) = (ox - xs[i], oy - ys[i]);
                        lanes[i] |= u32::from(dx * dx + dy * dy < limit2) << shift;
                    }
                }
            }
            let mut finished = [0u32; L];
            let mut any = 0;
            for i in 0..L {
                let end = over[i] | u32::from(done(lanes[i])) | u32::from(k[i] >= steps);
                finished[i] = live[i] & end;
                any |= finished[i];
            }
            if any == 0 {
                return false;
            }
            for i in 0..L {
                if finished[i] == 0 {
                    continue;
                }
                emit(cell[i], lanes[i]);
                if next < n {
                    (cell[i], k[i], lanes[i], over[i]) = (next, 0, 0, 0);
                    for (last, &d) in last.iter_mut().zip(&first) {
                        last[i] = d;
                    }
                    restarts.restart(i, model.input(action(next)));
                    next += 1;
                } else {
                    live[i] = 0;
                }
            }
            live.iter().all(|&l| l == 0)
        },
    );
}

/// Whether holding `action` from the scenario's start collides (the CR rule for one action).
pub fn collides<D: Dynamics>(model: &D, scenario: &Scenario, action: Action) -> bool {
    let mut hit = false;
    roll::<D, 1, false>(
        model,
        &Encounter::of(scenario),
        1,
        |_| action,
        |_, m| hit = m != 0,
    );
    hit
}

/// Calls `visit(i, j, mask)` for every grid cell (a_u index `i`, a_r index `j`; in no
/// particular order) with the mask of the obstacles that action hits (bit k: obstacle k; 0: no
/// collision).
pub fn for_each_cell<D: Dynamics>(
    model: &D,
    enc: &Encounter,
    grid: &Grid,
    visit: impl FnMut(u16, u16, u16),
) {
    cells(model, enc, grid, true, visit)
}

fn cells<D: Dynamics>(
    model: &D,
    enc: &Encounter,
    grid: &Grid,
    exhaustive: bool,
    mut visit: impl FnMut(u16, u16, u16),
) {
    let cell = |c: u32| {
        (
            (c / u32::from(grid.n_r)) as u16,
            (c % u32::from(grid.n_r)) as u16,
        )
    };
    let action = |c: u32| {
        let (i, j) = cell(c);
        grid.action(i, j)
    };
    // At most 16 obstacles: the masks fit in u16.
    let emit = |c: u32, mask: u32| {
        let (i, j) = cell(c);
        visit(i, j, mask as u16)
    };
    if exhaustive {
        roll::<D, LANES, true>(model, enc, grid.cells(), action, emit)
    } else {
        roll::<D, LANES, false>(model, enc, grid.cells(), action, emit)
    }
}

/// The collision risk of `scenario` for `model` on `grid` (module docs). Lanes stop as soon as
/// they collide, so this is the fast path; [`assess`] also says which obstacles threaten.
pub fn collision_risk<D: Dynamics>(model: &D, scenario: &Scenario, grid: &Grid) -> Risk {
    let mut hits = 0;
    cells(model, &Encounter::of(scenario), grid, false, |_, _, m| {
        hits += u32::from(m != 0)
    });
    Risk {
        hits,
        cells: grid.cells(),
    }
}

/// CR and the threatening obstacles of an encounter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Assessment {
    /// The collision risk over all obstacles together.
    pub risk: Risk,
    /// Bit k set: obstacle k is hit by at least one grid action (it threatens the agent).
    pub threatening: u16,
}

impl Assessment {
    /// Number of threatening obstacles.
    pub fn threatening_count(&self) -> u32 {
        self.threatening.count_ones()
    }
}

/// CR of `enc` and which of its obstacles threaten at least one grid action.
pub fn assess<D: Dynamics>(model: &D, enc: &Encounter, grid: &Grid) -> Assessment {
    let (mut hits, mut threatening) = (0, 0);
    for_each_cell(model, enc, grid, |_, _, m| {
        hits += u32::from(m != 0);
        threatening |= m;
    });
    Assessment {
        risk: Risk {
            hits,
            cells: grid.cells(),
        },
        threatening,
    }
}

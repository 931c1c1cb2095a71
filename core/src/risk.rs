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

/// Rollouts evaluated together by [`Dynamics::rollout_lanes`].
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

/// What a lane accumulates: a plain flag for the CR (which lets lanes stop at their first hit),
/// or a mask of which obstacles it met. The flag is faster (about 33 µs against 43 µs
/// for the 3-obstacle point-mass bench), so the CR path keeps it.
trait Hits: Copy + Default {
    /// Notes whether obstacle `bit` is within the collision distance now.
    fn record(&mut self, bit: usize, hit: bool);
    /// Whether this lane needs no more steps, given the mask of all obstacles.
    fn done(&self, all: u16) -> bool;
    /// The obstacles met (bit k: obstacle k; for a flag, bit 0 alone).
    fn mask(&self) -> u16;
}

impl Hits for bool {
    #[inline(always)]
    fn record(&mut self, _: usize, hit: bool) {
        *self |= hit;
    }
    #[inline(always)]
    fn done(&self, _: u16) -> bool {
        *self
    }
    fn mask(&self) -> u16 {
        u16::from(*self)
    }
}

impl Hits for u16 {
    #[inline(always)]
    fn record(&mut self, bit: usize, hit: bool) {
        *self |= u16::from(hit) << (bit & 15);
    }
    #[inline(always)]
    fn done(&self, all: u16) -> bool {
        *self == all
    }
    fn mask(&self) -> u16 {
        *self
    }
}

/// Rolls out up to `L` actions together and returns what each lane met; a lane is finished when
/// [`Hits::done`] or, under a profile that
/// [`stops_when_clear`](crate::preset::RiskProfile::stops_when_clear), once every obstacle
/// recedes or its heading has turned by more than π; all stop when every lane is finished or at
/// [`Preset::risk_steps`](crate::preset::Preset::risk_steps).
fn roll<D: Dynamics, const L: usize, H: Hits>(
    model: &D,
    enc: &Encounter,
    actions: &[Action; L],
) -> [H; L] {
    let p = model.preset();
    let dt = p.dt;
    let stops_when_clear = p.profile.stops_when_clear();
    // n ≤ 16 obstacles: the shift stays inside u32.
    let all = ((1u32 << enc.tracks.len().min(16)) - 1) as u16;
    let inputs = actions.map(|a| model.input(a));
    let start = enc.agent.pose;
    // Squared distance of every obstacle from every lane at the previous step (t = 0 first).
    let mut last = [[0.0f32; L]; MAX_RISK_OBSTACLES];
    for (l, &(x, y, _, _)) in last.iter_mut().zip(&enc.tracks) {
        let (dx, dy) = (x - start.x, y - start.y);
        *l = [dx * dx + dy * dy; L];
    }
    let mut over = [false; L];
    let mut lanes = [H::default(); L];
    // `Preset::collides`, hoisted: dx² + dy² against the squared collision distance.
    let limit2 = p.collision_limit_sq();
    model.rollout_lanes(&enc.agent, &inputs, p.risk_steps(), |k, xs, ys, psis| {
        let t = k as f32 * dt;
        if !stops_when_clear {
            for (bit, &(x, y, vx, vy)) in enc.tracks.iter().enumerate() {
                let (ox, oy) = (x + vx * t, y + vy * t);
                for ((h, px), py) in lanes.iter_mut().zip(xs).zip(ys) {
                    let (dx, dy) = (ox - px, oy - py);
                    h.record(bit, dx * dx + dy * dy < limit2);
                }
            }
            return lanes.iter().all(|h| h.done(all));
        }
        let mut receding = [true; L];
        for ((bit, &(x, y, vx, vy)), last) in enc.tracks.iter().enumerate().zip(&mut last) {
            let (ox, oy) = (x + vx * t, y + vy * t);
            for (((((h, px), py), d2_last), rec), o) in lanes
                .iter_mut()
                .zip(xs)
                .zip(ys)
                .zip(last.iter_mut())
                .zip(&mut receding)
                .zip(&over)
            {
                let (dx, dy) = (ox - px, oy - py);
                let d2 = dx * dx + dy * dy;
                h.record(bit, (d2 < limit2) & !o);
                *rec &= d2 > *d2_last;
                *d2_last = d2;
            }
        }
        for ((o, rec), psi) in over.iter_mut().zip(&receding).zip(psis) {
            *o |= *rec || libm::fabsf(psi - start.psi) > core::f32::consts::PI;
        }
        lanes.iter().zip(&over).all(|(h, &o)| o || h.done(all))
    });
    lanes
}

/// Whether holding `action` from the scenario's start collides (the CR rule for one action).
pub fn collides<D: Dynamics>(model: &D, scenario: &Scenario, action: Action) -> bool {
    roll::<D, 1, bool>(model, &Encounter::of(scenario), &[action]) == [true]
}

/// Calls `visit(i, j, mask)` for every grid cell (a_u index `i` outer, a_r index `j` inner) with
/// the mask of the obstacles that action hits (bit k: obstacle k; 0: no collision).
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
    let cells = grid.cells();
    let cell = |c: u32| {
        (
            (c / u32::from(grid.n_r)) as u16,
            (c % u32::from(grid.n_r)) as u16,
        )
    };
    let mut first = 0;
    while first < cells {
        // A chunk of LANES cells; a short last chunk repeats its final cell to fill the lanes.
        let actions: [Action; LANES] = core::array::from_fn(|l| {
            let (i, j) = cell((first + l as u32).min(cells - 1));
            grid.action(i, j)
        });
        let masks: [u16; LANES] = if exhaustive {
            roll::<D, LANES, u16>(model, enc, &actions)
        } else {
            roll::<D, LANES, bool>(model, enc, &actions).map(|h| h.mask())
        };
        for (l, &mask) in masks.iter().enumerate() {
            let c = first + l as u32;
            if c < cells {
                let (i, j) = cell(c);
                visit(i, j, mask);
            }
        }
        first += LANES as u32;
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

//! The test bench of the dynamics models, open loop (`veer-sim maneuver`): a model under fixed
//! inputs, and the standard turning-circle and zig-zag tests of ship maneuvering (ITTC
//! 7.5-04-02-01 practice) with their summary figures, which check the KVLCC2 MMG model against
//! its published trials (tests/tests/kvlcc2_maneuvers.rs). Not part of the closed loop.
//!
//! - `fixed`, `turning`, `zigzag`: the three modes; `report`: [`write_csv`] and the summaries'
//!   text. They share this module's types and checks (`use super::*`).
//!
//! Everything is computed in memory: [`run`] validates the whole [`Request`] first, so a bad
//! input gives an [`Error`] and no trajectory. [`write_csv`] writes `t,x,y,psi,u,v,r` (SI units,
//! radians; the midship position for the ship).
//!
//! # Time step
//! The model is stepped at `dt` and every step is one CSV row. Defaults: in fixed-input mode the
//! model's own preset Δt (0.1 s point mass and robot, 7 s ship: exactly the training dynamics);
//! in the turning-circle and zig-zag tests 1 s for the ship (7 s is too coarse to read an
//! overshoot or to follow a 2.32 °/s rudder ramp) and the preset Δt for the robot. With a changed
//! Δt the ship keeps its RK4 sub-step no longer than the default (`preset.dt / substeps` =
//! 3.5 s), so at `dt` ≤ 3.5 s it takes one RK4 step per row. The point mass and the robot use
//! the paper's update scheme at the chosen Δt.
//!
//! # Rudder (steering) actuator
//! The models take δ directly. In the tests the driver moves the commanded angle at
//! `rudder_rate` (default 2.32 °/s for the ship, SIMMAN 2008 full scale; instantaneous for the
//! robot) and holds, over each step, the exact time average of that ramp over the step. The step
//! in which the heading passes a zig-zag check is split at the (linearly interpolated) crossing
//! time and the reversal starts there, so the figures do not depend on `dt` (1 s and 0.1 s agree
//! within 0.01°).

use std::fmt;
use std::io::{self, Write};

use veer_core::dynamics::{
    Bicycle, BicycleInput, Dynamics, Kvlcc2, Kvlcc2Input, PointMass, PointMassInput,
};
use veer_core::state::{Action, State};
use veer_host::model::ModelKind;

mod fixed;
mod report;
mod turning;
mod zigzag;

use fixed::fixed;
pub use report::write_csv;
use turning::turning;
use zigzag::zigzag;

/// Largest number of steps a request may produce (memory guard: 10⁷ rows ≈ 0.6 GB of CSV).
pub const MAX_STEPS: u64 = 10_000_000;

/// Default heading change at which a turning circle stops, degrees.
pub const TURN_TOTAL_DEG: f64 = 720.0;

/// Default number of heading checks (rudder reversals) after which a zig-zag stops.
pub const ZIGZAG_CHECKS: u32 = 4;

/// Default rudder rate of the full-scale KVLCC2 in the tests, °/s (SIMMAN 2008).
pub const SHIP_RUDDER_RATE: f64 = 2.32;

/// Default output/step interval of the ship in the turning-circle and zig-zag tests, s.
pub const SHIP_MANEUVER_DT: f64 = 1.0;

/// A rejected request: the message says which value and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error(pub String);

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Error {}

fn err<T>(msg: impl Into<String>) -> Result<T, Error> {
    Err(Error(msg.into()))
}

/// Default initial surge u₀: the ship's design speed 7.97 m/s (15.5 kn), else the midpoint of
/// the preset's u₀ range.
fn default_u0(model: ModelKind) -> f64 {
    match model {
        ModelKind::Kvlcc2 => decimal(Kvlcc2::DESIGN_SPEED),
        _ => decimal(model.preset().u0.lerp(0.5)),
    }
}

/// The preset simulation step Δt, s (the f32 preset value read as its shortest decimal, so 0.1 s
/// is 0.1 and the CSV times stay round).
fn preset_dt(model: ModelKind) -> f64 {
    decimal(model.preset().dt)
}

/// Length scale for the summaries: L_pp = 320 m for the ship, none for the others.
fn length(model: ModelKind) -> Option<f64> {
    match model {
        ModelKind::Kvlcc2 => Some(f64::from(Kvlcc2::default().params.l_pp)),
        _ => None,
    }
}

/// Held inputs of the fixed-input mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Inputs {
    /// A normalised action (a_u, a_r) ∈ [−1, 1]², mapped by the model (SPEC §2).
    Action {
        /// a_u.
        au: f64,
        /// a_r.
        ar: f64,
    },
    /// Ship: propeller revolutions (1/s) and rudder angle (deg, positive to starboard).
    Ship {
        /// n_P, 1/s.
        rps: f64,
        /// δ, degrees.
        rudder_deg: f64,
    },
    /// Robot: surge force (N) and steering angle (deg, positive turns towards +ψ).
    Robot {
        /// τ_u, N.
        force: f64,
        /// δ, degrees.
        steer_deg: f64,
    },
    /// Point mass: surge force (N) and yaw torque (N m).
    PointMass {
        /// τ_u, N.
        force: f64,
        /// τ_r, N m.
        torque: f64,
    },
}

/// A turning-circle test: from a straight run, the rudder (steering) is put over to `angle_deg`
/// at t = 0 at `rate_deg_s`, propulsion held, until the heading has changed by `total_deg`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnSpec {
    /// Rudder (steering) angle, degrees; its sign chooses the side (positive: starboard).
    pub angle_deg: f64,
    /// Held propulsion: n_P (1/s) for the ship (default 1.75), surge force (N) for the robot
    /// (default 0).
    pub propulsion: Option<f64>,
    /// Rudder rate, °/s; `None`: the model default (2.32 ship, instantaneous robot).
    pub rate_deg_s: Option<f64>,
    /// Heading change at which to stop, degrees (default [`TURN_TOTAL_DEG`]).
    pub total_deg: f64,
    /// Time limit, s (default 10⁴ s ship, 10³ s robot).
    pub max_duration: Option<f64>,
}

/// A zig-zag test `angle_deg`/`check_deg`: rudder to ±`angle_deg`, reversed each time the heading
/// change reaches ±`check_deg`; the first execute (t = 0) is to the side of the sign of
/// `angle_deg`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZigZagSpec {
    /// Rudder angle, degrees; negative starts to port.
    pub angle_deg: f64,
    /// Heading-change check, degrees (> 0).
    pub check_deg: f64,
    /// Held propulsion, as in [`TurnSpec::propulsion`].
    pub propulsion: Option<f64>,
    /// Rudder rate, as in [`TurnSpec::rate_deg_s`].
    pub rate_deg_s: Option<f64>,
    /// Stop at this heading check (default [`ZIGZAG_CHECKS`]).
    pub checks: u32,
    /// Time limit, as in [`TurnSpec::max_duration`].
    pub max_duration: Option<f64>,
}

/// What to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mode {
    /// Held inputs for `duration` seconds (rounded up to whole steps).
    Fixed {
        /// The held inputs.
        inputs: Inputs,
        /// Duration, s (> 0).
        duration: f64,
    },
    /// The turning-circle test.
    TurningCircle(TurnSpec),
    /// The zig-zag test.
    ZigZag(ZigZagSpec),
}

/// A complete request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Request {
    /// The model.
    pub model: ModelKind,
    /// The mode.
    pub mode: Mode,
    /// Initial surge u₀, m/s (≥ 0; default: the ship's design speed, else the midpoint of the preset's u₀ range).
    pub u0: Option<f64>,
    /// Initial yaw rate r₀, rad/s (the robot ignores it: its r is algebraic).
    pub r0: f64,
    /// Step/output interval, s (default: see the module doc).
    pub dt: Option<f64>,
}

/// One CSV row: time and state after that many steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// State (x, y, ψ, u, v, r).
    pub state: State,
}

/// Figures of a turning circle (distances in m, relative to the start, in the frame of the
/// initial heading; transfer positive towards the turn).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TurningSummary {
    /// Rudder angle, degrees.
    pub angle_deg: f64,
    /// Advance: distance along the initial heading when the heading has changed by 90°.
    pub advance: Option<f64>,
    /// Transfer at 90° heading change.
    pub transfer: Option<f64>,
    /// Tactical diameter: transfer at 180° heading change.
    pub tactical_diameter: Option<f64>,
    /// Steady turning diameter: distance between the positions at 540° and 720° heading change
    /// (half a steady turn apart).
    pub steady_diameter: Option<f64>,
    /// Time to 90° heading change, s.
    pub t90: Option<f64>,
    /// Time to 180° heading change, s.
    pub t180: Option<f64>,
    /// Speed √(u² + v²) at the end, m/s.
    pub final_speed: f64,
    /// Yaw rate at the end, rad/s.
    pub final_r: f64,
    /// L_pp for the ship.
    pub length: Option<f64>,
}

/// Figures of a zig-zag test.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ZigZagSummary {
    /// Rudder angle, degrees (signed: the first execute's side).
    pub angle_deg: f64,
    /// Heading check, degrees.
    pub check_deg: f64,
    /// Time from the first rudder execute (t = 0) to the first heading check, s.
    pub t_first_check: Option<f64>,
    /// Overshoot angles (deg) after the 1st, 2nd and 3rd reversal, as far as reached.
    pub overshoots: [Option<f64>; 3],
    /// Times of the heading extremes that define them, s.
    pub t_overshoots: [Option<f64>; 3],
    /// Times of the rudder reversals (heading checks), s.
    pub t_checks: [Option<f64>; 4],
}

/// The figures of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Summary {
    /// Fixed inputs: the final state.
    Fixed(Sample),
    /// Turning circle.
    Turning(TurningSummary),
    /// Zig-zag.
    ZigZag(ZigZagSummary),
}

/// A finished run.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The model.
    pub model: ModelKind,
    /// The step/output interval used, s.
    pub dt: f64,
    /// The rows, starting with t = 0.
    pub samples: Vec<Sample>,
    /// The figures.
    pub summary: Summary,
}

/// The f64 nearest to the shortest decimal that round-trips `x` (0.1f32 → 0.1).
fn decimal(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(f64::from(x))
}

fn finite(x: f64, what: &str) -> Result<f64, Error> {
    if x.is_finite() {
        Ok(x)
    } else {
        err(format!("{what} must be a finite number, got {x}"))
    }
}

fn positive(x: f64, what: &str) -> Result<f64, Error> {
    if finite(x, what)? > 0.0 {
        Ok(x)
    } else {
        err(format!("{what} must be positive, got {x}"))
    }
}

fn bounded(x: f64, bound: f64, what: &str) -> Result<f64, Error> {
    if finite(x, what)?.abs() <= bound {
        Ok(x)
    } else {
        err(format!("{what} must lie within ±{bound:e}, got {x}"))
    }
}

fn angle(x: f64, what: &str) -> Result<f64, Error> {
    if finite(x, what)?.abs() <= 90.0 {
        Ok(x)
    } else {
        err(format!("{what} must lie within ±90°, got {x}"))
    }
}

fn unit(x: f64, what: &str) -> Result<f64, Error> {
    if (-1.0..=1.0).contains(&finite(x, what)?) {
        Ok(x)
    } else {
        err(format!("{what} must lie in [-1, 1], got {x}"))
    }
}

fn step_count(duration: f64, dt: f64) -> Result<u64, Error> {
    let n = (duration / dt - 1e-9).ceil().max(1.0);
    if n <= MAX_STEPS as f64 {
        Ok(n as u64)
    } else {
        err(format!(
            "duration / dt = {duration} s / {dt} s needs more than {MAX_STEPS} steps"
        ))
    }
}

/// Time k·dt, rounded to 1 ns so that the CSV shows 0.3 rather than 0.30000000000000004.
fn time(k: u64, dt: f64) -> f64 {
    (k as f64 * dt * 1e9).round() / 1e9
}

/// The ship with step `dt`, its RK4 sub-step kept no longer than the default one.
pub fn ship_with_dt(dt: f32) -> Kvlcc2 {
    ship_at(&Kvlcc2::default(), dt)
}

/// `base` with step `dt` and RK4 sub-steps of at most `base.preset.dt / base.substeps`.
fn ship_at(base: &Kvlcc2, dt: f32) -> Kvlcc2 {
    let mut m = *base;
    let h = base.preset.dt / base.substeps.max(1) as f32;
    m.substeps = ((dt / h) - 1e-6).ceil().max(1.0) as u32;
    m.preset.dt = dt;
    m
}

/// An angle-steered model for the tests, stepped over any interval.
enum Plant {
    Robot(Bicycle),
    Ship(Kvlcc2),
}

impl Plant {
    /// Advances `s` by `h` seconds with the inputs held.
    fn step(&self, s: &State, propulsion: f32, angle: f32, h: f64) -> State {
        match self {
            Plant::Robot(base) => {
                let mut m = *base;
                m.preset.dt = h as f32;
                m.step(
                    s,
                    &BicycleInput {
                        tau_u: propulsion,
                        delta: angle,
                    },
                )
            }
            Plant::Ship(base) => ship_at(base, h as f32).step(
                s,
                &Kvlcc2Input {
                    n_p: propulsion,
                    delta: angle,
                },
            ),
        }
    }
}

/// The rudder actuator: moves towards the command at a rate (rad/s; `None`: instantly).
struct Actuator {
    angle: f64,
    rate: Option<f64>,
}

impl Actuator {
    /// Advances by `dt` towards `cmd` and returns the mean angle over the step (exact for a
    /// ramp that may saturate within the step).
    fn advance(&mut self, cmd: f64, dt: f64) -> f64 {
        let a = self.angle;
        let Some(rate) = self.rate else {
            self.angle = cmd;
            return cmd;
        };
        let gap = cmd - a;
        let tau = gap.abs() / rate;
        if tau >= dt {
            let moved = gap.signum() * rate * dt;
            self.angle = a + moved;
            a + 0.5 * moved
        } else {
            self.angle = cmd;
            cmd - gap * tau / (2.0 * dt)
        }
    }
}

/// The model instances a run uses; `Default` gives the SPEC §2 models. Pass modified copies to
/// [`run_with`] to run the same maneuvers with other parameters (their preset Δt is replaced by
/// the run's step, see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Models {
    /// The point mass.
    pub point_mass: PointMass,
    /// The mobile robot.
    pub robot: Bicycle,
    /// The ship.
    pub ship: Kvlcc2,
}

/// Validates `req` and runs it with the default models.
pub fn run(req: &Request) -> Result<Run, Error> {
    run_with(req, &Models::default())
}

/// Validates `req` and runs it with `models`.
pub fn run_with(req: &Request, models: &Models) -> Result<Run, Error> {
    let model = req.model;
    let u0 = match req.u0 {
        Some(u) => {
            if !(0.0..=1000.0).contains(&finite(u, "u0")?) {
                return err(format!("u0 must lie in [0, 1000] m/s, got {u}"));
            }
            u
        }
        None => default_u0(model),
    };
    let r0 = finite(req.r0, "r0")?;
    if r0.abs() > 1.0 {
        return err(format!("r0 must lie within ±1 rad/s, got {r0}"));
    }
    let maneuver = !matches!(req.mode, Mode::Fixed { .. });
    let dt = match req.dt {
        Some(dt) => positive(dt, "dt")?,
        None if maneuver && model == ModelKind::Kvlcc2 => SHIP_MANEUVER_DT,
        None => preset_dt(model),
    };
    if dt > 3600.0 {
        return err(format!("dt must be at most 3600 s, got {dt}"));
    }
    let r0 = if model == ModelKind::Robot { 0.0 } else { r0 };
    let s0 = State::new(0.0, 0.0, 0.0, u0 as f32, 0.0, r0 as f32);
    match req.mode {
        Mode::Fixed { inputs, duration } => {
            let duration = positive(duration, "duration")?;
            let steps = step_count(duration, dt)?;
            fixed(model, models, inputs, s0, dt, steps)
        }
        Mode::TurningCircle(spec) => {
            let a = angle(spec.angle_deg, "rudder angle")?;
            if a == 0.0 {
                return err("a turning circle needs a non-zero rudder angle");
            }
            let total = positive(spec.total_deg, "total heading change")?;
            if total < 180.0 {
                return err(format!(
                    "total heading change must be at least 180°, got {total}"
                ));
            }
            let (plant, prop, rate, cap) = angle_plant(
                model,
                models,
                spec.propulsion,
                spec.rate_deg_s,
                spec.max_duration,
            )?;
            let steps = step_count(cap, dt)?;
            Ok(turning(model, &plant, s0, dt, steps, a, prop, rate, total))
        }
        Mode::ZigZag(spec) => {
            let a = angle(spec.angle_deg, "zig-zag rudder angle")?;
            if a == 0.0 {
                return err("a zig-zag needs a non-zero rudder angle");
            }
            let check = positive(spec.check_deg, "zig-zag heading check")?;
            if check >= 180.0 {
                return err(format!(
                    "zig-zag heading check must be below 180°, got {check}"
                ));
            }
            if spec.checks == 0 || spec.checks > 1000 {
                return err(format!(
                    "zig-zag checks must be 1..=1000, got {}",
                    spec.checks
                ));
            }
            let (plant, prop, rate, cap) = angle_plant(
                model,
                models,
                spec.propulsion,
                spec.rate_deg_s,
                spec.max_duration,
            )?;
            let steps = step_count(cap, dt)?;
            Ok(zigzag(
                model,
                &plant,
                s0,
                dt,
                steps,
                a,
                check,
                spec.checks,
                prop,
                rate,
            ))
        }
    }
}

/// The plant, propulsion, actuator rate (rad/s) and time limit of a test.
fn angle_plant(
    model: ModelKind,
    models: &Models,
    propulsion: Option<f64>,
    rate_deg_s: Option<f64>,
    max_duration: Option<f64>,
) -> Result<(Plant, f32, Option<f64>, f64), Error> {
    let rate = match rate_deg_s {
        Some(r) => Some(positive(r, "rudder rate")?.to_radians()),
        None if model == ModelKind::Kvlcc2 => Some(SHIP_RUDDER_RATE.to_radians()),
        None => None,
    };
    let (plant, prop, cap) = match model {
        ModelKind::Kvlcc2 => {
            let n = propulsion.unwrap_or(f64::from(Kvlcc2::DESIGN_RPS));
            if !(0.0..=10.0).contains(&finite(n, "rps")?) {
                return err(format!("rps must lie in [0, 10] 1/s, got {n}"));
            }
            (Plant::Ship(models.ship), n, 10_000.0)
        }
        ModelKind::Robot => {
            let f = bounded(propulsion.unwrap_or(0.0), 1e6, "force")?;
            (Plant::Robot(models.robot), f, 1000.0)
        }
        ModelKind::PointMass => {
            return err(
                "the point mass has no rudder or steering angle: turning-circle and zig-zag \
                 tests need --model robot or kvlcc2 (use fixed inputs for the point mass)",
            )
        }
    };
    let cap = match max_duration {
        Some(d) => positive(d, "duration")?,
        None => cap,
    };
    Ok((plant, prop as f32, rate, cap))
}

/// Start-frame coordinates of a sample: (advance, transfer towards `side`, heading change
/// towards `side`, in degrees).
fn frame(s: &State, s0: &State, side: f64) -> (f64, f64, f64) {
    let (dx, dy) = (
        f64::from(s.pose.x - s0.pose.x),
        f64::from(s.pose.y - s0.pose.y),
    );
    let psi0 = f64::from(s0.pose.psi);
    let (sn, cs) = psi0.sin_cos();
    let adv = dx * cs + dy * sn;
    let tr = side * (-dx * sn + dy * cs);
    let h = side * f64::from(s.pose.psi - s0.pose.psi).to_degrees();
    (adv, tr, h)
}

/// First crossing of heading change `target` (rising): interpolated (t, advance, transfer).
fn crossing(samples: &[Sample], side: f64, target: f64) -> Option<(f64, f64, f64)> {
    let s0 = samples.first()?.state;
    let mut prev: Option<(f64, (f64, f64, f64))> = None;
    for smp in samples {
        let cur = frame(&smp.state, &s0, side);
        if cur.2 >= target {
            let (t0, p) = prev.unwrap_or((smp.t, cur));
            let span = cur.2 - p.2;
            let w = if span > 0.0 {
                (target - p.2) / span
            } else {
                1.0
            };
            let lerp = |a: f64, b: f64| a + w * (b - a);
            return Some((lerp(t0, smp.t), lerp(p.0, cur.0), lerp(p.1, cur.1)));
        }
        prev = Some((smp.t, cur));
    }
    None
}

/// Interpolated earth position at the first crossing of heading change `target`.
fn position_at(samples: &[Sample], side: f64, target: f64) -> Option<(f64, f64)> {
    let s0 = samples.first()?.state;
    let mut prev: Option<(f64, f64, f64)> = None;
    for smp in samples {
        let (x, y) = (f64::from(smp.state.pose.x), f64::from(smp.state.pose.y));
        let h = frame(&smp.state, &s0, side).2;
        if h >= target {
            let (px, py, ph) = prev.unwrap_or((x, y, h));
            let w = if h > ph {
                (target - ph) / (h - ph)
            } else {
                1.0
            };
            return Some((px + w * (x - px), py + w * (y - py)));
        }
        prev = Some((x, y, h));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actuator_mean_is_exact() {
        let mut a = Actuator {
            angle: 0.0,
            rate: Some(1.0),
        };
        // Ramp 0 → 1 over the step: mean ½.
        assert!((a.advance(5.0, 1.0) - 0.5).abs() < 1e-12);
        // From 1 to 1.5 in 0.5 of a 1 s step, then held: mean (1.25·0.5 + 1.5·0.5) = 1.375.
        assert!((a.advance(1.5, 1.0) - 1.375).abs() < 1e-12);
        assert_eq!(a.angle, 1.5);
        let mut b = Actuator {
            angle: 0.0,
            rate: None,
        };
        assert_eq!(b.advance(-0.3, 1.0), -0.3);
    }

    /// The robot under a held steering angle drives an exact circle of radius R = l_r / sin β
    /// whose course starts at β: the summary must find its advance, transfer and diameters.
    #[test]
    fn robot_turning_circle_matches_geometry() {
        let req = Request {
            model: ModelKind::Robot,
            mode: Mode::TurningCircle(TurnSpec {
                angle_deg: 5.0,
                propulsion: None,
                rate_deg_s: None,
                total_deg: TURN_TOTAL_DEG,
                max_duration: None,
            }),
            u0: None,
            r0: 0.0,
            dt: Some(0.01),
        };
        let Ok(Run {
            summary: Summary::Turning(t),
            ..
        }) = run(&req)
        else {
            panic!("turning circle failed");
        };
        let robot = Bicycle::default();
        let beta = f64::from(robot.slip_angle(5f32.to_radians()));
        let r = f64::from(robot.l_r) / beta.sin();
        let close = |x: Option<f64>, want: f64| x.is_some_and(|x| (x - want).abs() < 2e-3 * r);
        assert!(close(t.advance, r * (beta.cos() - beta.sin())), "{t:?}");
        assert!(close(t.transfer, r * (beta.cos() + beta.sin())), "{t:?}");
        assert!(close(t.tactical_diameter, 2.0 * r * beta.cos()), "{t:?}");
        assert!(close(t.steady_diameter, 2.0 * r), "{t:?}");
        assert!(t.length.is_none());
    }

    #[test]
    fn ship_dt_keeps_substep() {
        assert_eq!(ship_with_dt(7.0).substeps, 2);
        assert_eq!(ship_with_dt(1.0).substeps, 1);
        assert_eq!(ship_with_dt(3.5).substeps, 1);
        assert_eq!(ship_with_dt(10.0).substeps, 3);
    }
}

//! Fixed-input runs: the model under held inputs for a duration.

use super::*;

pub(super) fn fixed(
    model: ModelKind,
    models: &Models,
    inputs: Inputs,
    s0: State,
    dt: f64,
    steps: u64,
) -> Result<Run, Error> {
    let dtf = dt as f32;
    let action = |au: f64, ar: f64| -> Result<Action, Error> {
        let (au, ar) = (unit(au, "action a_u")?, unit(ar, "action a_r")?);
        Action::new(au as f32, ar as f32).map_err(|e| Error(e.to_string()))
    };
    let samples = match (model, inputs) {
        (ModelKind::Kvlcc2, i) => {
            let m = ship_at(&models.ship, dtf);
            let input = match i {
                Inputs::Action { au, ar } => m.input(action(au, ar)?),
                Inputs::Ship { rps, rudder_deg } => {
                    if !(0.0..=10.0).contains(&finite(rps, "rps")?) {
                        return err(format!("rps must lie in [0, 10] 1/s, got {rps}"));
                    }
                    Kvlcc2Input {
                        n_p: rps as f32,
                        delta: angle(rudder_deg, "rudder angle")?.to_radians() as f32,
                    }
                }
                _ => return err("kvlcc2 takes --rps/--rudder-deg or --action"),
            };
            hold(&m, &input, s0, dt, steps)
        }
        (ModelKind::Robot, i) => {
            let mut m = models.robot;
            m.preset.dt = dtf;
            let input = match i {
                Inputs::Action { au, ar } => m.input(action(au, ar)?),
                Inputs::Robot { force, steer_deg } => BicycleInput {
                    tau_u: bounded(force, 1e6, "force")? as f32,
                    delta: angle(steer_deg, "steering angle")?.to_radians() as f32,
                },
                _ => return err("robot takes --force/--steer-deg or --action"),
            };
            hold(&m, &input, s0, dt, steps)
        }
        (ModelKind::PointMass, i) => {
            let mut m = models.point_mass;
            m.preset.dt = dtf;
            let input = match i {
                Inputs::Action { au, ar } => m.input(action(au, ar)?),
                Inputs::PointMass { force, torque } => PointMassInput {
                    tau_u: bounded(force, 1e6, "force")? as f32,
                    tau_r: bounded(torque, 1e6, "torque")? as f32,
                },
                _ => return err("point-mass takes --force/--torque or --action"),
            };
            hold(&m, &input, s0, dt, steps)
        }
    };
    let last = samples
        .last()
        .copied()
        .unwrap_or(Sample { t: 0.0, state: s0 });
    Ok(Run {
        model,
        dt,
        samples,
        summary: Summary::Fixed(last),
    })
}

fn hold<M: Dynamics>(m: &M, input: &M::Input, s0: State, dt: f64, steps: u64) -> Vec<Sample> {
    let mut out = Vec::with_capacity(steps as usize + 1);
    out.push(Sample { t: 0.0, state: s0 });
    let mut s = s0;
    for k in 1..=steps {
        s = m.step(&s, input);
        out.push(Sample {
            t: time(k, dt),
            state: s,
        });
    }
    out
}

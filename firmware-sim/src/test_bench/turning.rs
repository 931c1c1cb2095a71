//! The turning-circle test: advance, transfer, tactical diameter, steady turning.

use super::*;

#[allow(clippy::too_many_arguments)]
pub(super) fn turning(
    model: ModelKind,
    plant: &Plant,
    s0: State,
    dt: f64,
    steps: u64,
    angle_deg: f64,
    prop: f32,
    rate: Option<f64>,
    total: f64,
) -> Run {
    let side = angle_deg.signum();
    let cmd = angle_deg.to_radians();
    let mut act = Actuator { angle: 0.0, rate };
    let mut samples = vec![Sample { t: 0.0, state: s0 }];
    let mut s = s0;
    for k in 1..=steps {
        let delta = act.advance(cmd, dt);
        s = plant.step(&s, prop, delta as f32, dt);
        samples.push(Sample {
            t: time(k, dt),
            state: s,
        });
        if frame(&s, &s0, side).2 >= total || !s.is_finite() {
            break;
        }
    }
    let at90 = crossing(&samples, side, 90.0);
    let at180 = crossing(&samples, side, 180.0);
    let steady = match (
        position_at(&samples, side, total - 180.0),
        position_at(&samples, side, total),
    ) {
        (Some(a), Some(b)) if total >= 360.0 => Some((b.0 - a.0).hypot(b.1 - a.1)),
        _ => None,
    };
    let end = s.twist;
    let summary = TurningSummary {
        angle_deg,
        advance: at90.map(|c| c.1),
        transfer: at90.map(|c| c.2),
        tactical_diameter: at180.map(|c| c.2),
        steady_diameter: steady,
        t90: at90.map(|c| c.0),
        t180: at180.map(|c| c.0),
        final_speed: f64::from(end.u).hypot(f64::from(end.v)),
        final_r: f64::from(end.r),
        length: length(model),
    };
    Run {
        model,
        dt,
        samples,
        summary: Summary::Turning(summary),
    }
}

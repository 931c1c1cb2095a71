//! The zig-zag test: overshoot angles and the times of the checks.

use super::*;

#[allow(clippy::too_many_arguments)]
pub(super) fn zigzag(
    model: ModelKind,
    plant: &Plant,
    s0: State,
    dt: f64,
    steps: u64,
    angle_deg: f64,
    check: f64,
    checks: u32,
    prop: f32,
    rate: Option<f64>,
) -> Run {
    let side = angle_deg.signum();
    let amp = angle_deg.abs().to_radians();
    let mut act = Actuator { angle: 0.0, rate };
    let mut samples = vec![Sample { t: 0.0, state: s0 }];
    let mut summary = ZigZagSummary {
        angle_deg,
        check_deg: check,
        ..ZigZagSummary::default()
    };
    // Phase k: rudder to side·(−1)^k·amp, waiting for h·(−1)^k ≥ check. The step in which the
    // heading passes the check is split at the (linearly interpolated) crossing time, so the
    // reversal starts exactly there and not at the next sample.
    let mut phase: u32 = 0;
    let mut extreme = 0.0f64;
    let mut t_extreme = 0.0f64;
    let mut s = s0;
    let mut h_prev = 0.0f64;
    for k in 1..=steps {
        let (t0, t) = (time(k - 1, dt), time(k, dt));
        let sign = if phase % 2 == 0 { 1.0 } else { -1.0 };
        let cmd = side * sign * amp;
        let saved = act.angle;
        let mut next = plant.step(&s, prop, act.advance(cmd, dt) as f32, dt);
        if !next.is_finite() {
            samples.push(Sample { t, state: next });
            break;
        }
        let mut h = frame(&next, &s0, side).2;
        // Track the extreme heading on the previous phase's side: its overshoot.
        if phase >= 1 && -sign * h > -sign * extreme {
            extreme = h;
            t_extreme = t;
        }
        if sign * h >= check {
            let w = if h != h_prev {
                ((sign * check - h_prev) / (h - h_prev)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            let tau = w * dt;
            act.angle = saved;
            let mid = if tau > 1e-9 {
                plant.step(&s, prop, act.advance(cmd, tau) as f32, tau)
            } else {
                s
            };
            let t_check = t0 + tau;
            if let Some(slot) = summary.t_checks.get_mut(phase as usize) {
                *slot = Some(t_check);
            }
            if phase == 0 {
                summary.t_first_check = Some(t_check);
            } else if let (Some(o), Some(to)) = (
                summary.overshoots.get_mut(phase as usize - 1),
                summary.t_overshoots.get_mut(phase as usize - 1),
            ) {
                *o = Some(-sign * extreme - check);
                *to = Some(t_extreme);
            }
            phase += 1;
            extreme = frame(&mid, &s0, side).2;
            t_extreme = t_check;
            let rest = dt - tau;
            next = if rest > 1e-9 {
                plant.step(&mid, prop, act.advance(-cmd, rest) as f32, rest)
            } else {
                mid
            };
            h = frame(&next, &s0, side).2;
            if sign * h > sign * extreme {
                extreme = h;
                t_extreme = t;
            }
        }
        s = next;
        samples.push(Sample { t, state: s });
        if phase >= checks {
            break;
        }
        h_prev = h;
    }
    // An overshoot whose extreme was passed before the run ended (heading turned back).
    if phase >= 1 {
        let prev_sign = if phase % 2 == 0 { -1.0 } else { 1.0 };
        let h_end = frame(&s, &s0, side).2;
        if prev_sign * h_end < prev_sign * extreme {
            if let (Some(o), Some(to)) = (
                summary.overshoots.get_mut(phase as usize - 1),
                summary.t_overshoots.get_mut(phase as usize - 1),
            ) {
                if o.is_none() {
                    *o = Some(prev_sign * extreme - check);
                    *to = Some(t_extreme);
                }
            }
        }
    }
    Run {
        model,
        dt,
        samples,
        summary: Summary::ZigZag(summary),
    }
}

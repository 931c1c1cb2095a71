//! KVLCC2 (veer-core's MMG model, full scale) in the standard maneuvers, against published
//! figures, through veer-sim's maneuver driver (ITTC practice: straight approach at 15.5 kn,
//! n_P = 1.75 rps held, rudder moved at 2.32 °/s, rudder execute at t = 0).
//!
//! # References
//! - SPEC §2: "advance and tactical diameter are each close to 3.1 L_pp" for the 35° turning
//!   circle; design condition 15.5 kn (7.97 m/s) at about 1.75 rps.
//! - Yasukawa & Yoshimura (2015), J. Mar. Sci. Technol. 20:37–52, compare their simulation with
//!   free-running tests in figures; their tabulated values could not be retrieved here (the
//!   stored copy of the paper gives only its introduction), so they are not used.
//! - SIMMAN 2008, MARIN free-running model tests of KVLCC2 (7 m model, λ = 45.7; approach at
//!   15.5 kn full scale, constant rpm, rudder rate 2.32 °/s full scale: SIMMAN case 1.2
//!   description, simman2020.kr/contents/test_case_1.2.php). The time series are public as
//!   full-scale-equivalent files `MARIN_FREE_KVLCC2_{tc_35,zz_10,zz_-10,zz_20,zz_-20}_m.dat` in
//!   github.com/martinlarsalbert/System-identification-of-Vessel-Manoeuvring-Models
//!   (data/01_raw/kvlcc2/). MARIN's rudder sign is opposite to MMG's (their +δ turns to port,
//!   heading decreasing), so `tc_35` is a port turn and `zz_10` (10/−10) starts to port. The
//!   figures below were read from those series (3 significant digits; where the initial
//!   heading was not read it is taken as 0, ±0.4°):
//!
//! | MARIN run | measured | this model | deviation |
//! |---|---|---|---|
//! | 35° port turn: advance | ≈ 3.1 L (990–1010 m) | 3.09 L (989 m) | ≈ 0 % |
//! | 35° port turn: tactical diameter | 3.07 L (981 m) | 3.10 L (991 m) | +1 % |
//! | 10/10 port first: time to 1st check | 69.8 s | 68.8 s | −1 % |
//! | 10/10 port first: 1st / 2nd overshoot | 9.3° / 15.1° | 7.2° / 9.0° | −23 % / −41 % |
//! | 10/10 starboard first: 1st overshoot | 8.2° | 5.0° | −39 % |
//! | 20/20 port first: 1st / 2nd overshoot | 15.0° / 13.5° | 13.9° / 11.8° | −7 % / −13 % |
//! | 20/20 starboard first: 1st overshoot | 13.7° | 10.6° | −22 % |
//!
//! The turning circle and the initial turning time agree; the overshoots are under-predicted,
//! the more so the smaller the rudder angle: with the SPEC coefficients the model is more
//! yaw-stable than MARIN's free-running model. No implementation error explains this (the
//! equations were re-checked term by term against Yasukawa & Yoshimura; the pitfalls named in
//! SPEC are avoided and tested in veer-core). One identified contributor is propeller loading:
//! MARIN ran at the *ship* self-propulsion point, while R'_0 = 0.022 balanced at 1.75 rps loads
//! the propeller more and so strengthens the rudder; lowering R'_0 to 0.016 (and n_P to 1.54 rps
//! to keep 7.97 m/s) raises the 10/10 overshoots by 4–13 % only, so most of the gap is a
//! model–experiment difference, not a scale effect.
//!
//! # Tolerances
//! - Turning circle: ±10 % of 3.1 L_pp (SPEC; both MARIN figures lie within 1 % of it).
//! - Time to the first heading check and the port-first 20/20 overshoots: ±20 % of MARIN. The
//!   band covers the initial-heading reading (±0.4°, ±3 %) and the propeller-loading scale
//!   effect quantified above (up to ≈ 15 %).
//! - The remaining overshoots deviate by more than that; they are asserted as the documented
//!   under-prediction (model between 50 % and 100 % of the measurement) and, separately, pinned
//!   to this model's values so that any change of the model shows up.

use veer_host::model::ModelKind;
use veer_sim::test_bench::{
    run, Inputs, Mode, Request, Run, Summary, TurnSpec, TurningSummary, ZigZagSpec, ZigZagSummary,
    TURN_TOTAL_DEG, ZIGZAG_CHECKS,
};

const L_PP: f64 = 320.0;

fn ship(mode: Mode) -> Run {
    let req = Request {
        model: ModelKind::Kvlcc2,
        mode,
        u0: None,
        r0: 0.0,
        dt: None,
    };
    match run(&req) {
        Ok(r) => r,
        Err(e) => panic!("maneuver rejected: {e}"),
    }
}

fn turning(angle_deg: f64) -> (TurningSummary, Run) {
    let r = ship(Mode::TurningCircle(TurnSpec {
        angle_deg,
        propulsion: None,
        rate_deg_s: None,
        total_deg: TURN_TOTAL_DEG,
        max_duration: None,
    }));
    match r.summary {
        Summary::Turning(t) => (t, r),
        other => panic!("not a turning summary: {other:?}"),
    }
}

fn zigzag(angle_deg: f64) -> ZigZagSummary {
    let r = ship(Mode::ZigZag(ZigZagSpec {
        angle_deg,
        check_deg: angle_deg.abs(),
        propulsion: None,
        rate_deg_s: None,
        checks: ZIGZAG_CHECKS,
        max_duration: None,
    }));
    match r.summary {
        Summary::ZigZag(z) => z,
        other => panic!("not a zig-zag summary: {other:?}"),
    }
}

fn value(x: Option<f64>, what: &str) -> f64 {
    match x {
        Some(v) => v,
        None => panic!("{what} not reached"),
    }
}

fn within(x: f64, reference: f64, rel: f64, what: &str) {
    let dev = (x - reference) / reference;
    assert!(
        dev.abs() <= rel,
        "{what}: {x:.3} vs {reference:.3} ({:+.1} %, allowed ±{:.0} %)",
        100.0 * dev,
        100.0 * rel
    );
}

#[test]
fn turning_circle_35_deg_advance_and_tactical_diameter_near_3_1_lpp() {
    for angle in [35.0, -35.0] {
        let (t, _) = turning(angle);
        let advance = value(t.advance, "advance") / L_PP;
        let tactical = value(t.tactical_diameter, "tactical diameter") / L_PP;
        eprintln!("35° turn {angle:+}: advance {advance:.3} L, tactical diameter {tactical:.3} L");
        within(advance, 3.1, 0.10, "advance / L_pp");
        within(tactical, 3.1, 0.10, "tactical diameter / L_pp");
        // IMO MSC.137(76): advance ≤ 4.5 L, tactical diameter ≤ 5 L.
        assert!(advance <= 4.5 && tactical <= 5.0);
    }
    // MARIN's 35° port turn (see the module doc).
    let (port, _) = turning(-35.0);
    within(
        value(port.advance, "advance") / L_PP,
        3.1,
        0.10,
        "advance vs MARIN",
    );
    within(
        value(port.tactical_diameter, "tactical diameter") / L_PP,
        3.07,
        0.10,
        "tactical diameter vs MARIN",
    );
}

#[test]
fn positive_rudder_turns_to_starboard() {
    // x north, y east: a starboard turn has ψ growing and the ship moving to +y.
    let (stbd, r) = turning(35.0);
    let t90 = value(stbd.t90, "90°");
    let at90 = r
        .samples
        .iter()
        .find(|s| s.t >= t90)
        .unwrap_or_else(|| panic!("no sample after 90°"));
    assert!(
        at90.state.pose.psi > 1.5 && at90.state.pose.y > 300.0,
        "{at90:?}"
    );
    assert!(r.samples.iter().all(|s| s.state.twist.r >= 0.0));
    let (_, r) = turning(-35.0);
    let last = r.samples.last().unwrap_or_else(|| panic!("empty run"));
    assert!(last.state.pose.psi < -4.0 * std::f32::consts::PI);
    // The rudder's kick moves the stern out first; after a minute the ship is on the port side.
    assert!(r
        .samples
        .iter()
        .all(|s| s.state.twist.r <= 0.0 && (s.t < 60.0 || s.state.pose.y < 0.0)));
    // Port and starboard differ (C_2 and γ_R depend on the sign of β_P, β_R) but only a little.
    let (p, _) = turning(-35.0);
    within(
        value(p.tactical_diameter, "port"),
        value(stbd.tactical_diameter, "starboard"),
        0.05,
        "port vs starboard tactical diameter",
    );
    // Zig-zag: the first rudder execute to starboard makes the heading grow to +10° first.
    let r = ship(Mode::ZigZag(ZigZagSpec {
        angle_deg: 10.0,
        check_deg: 10.0,
        propulsion: None,
        rate_deg_s: None,
        checks: 1,
        max_duration: None,
    }));
    let last = r.samples.last().unwrap_or_else(|| panic!("empty run"));
    assert!(
        (last.state.pose.psi.to_degrees() - 10.0).abs() < 0.2,
        "{last:?}"
    );
    assert!(r.samples.iter().all(|s| s.state.pose.psi >= 0.0));
}

#[test]
fn straight_run_at_1_75_rps_settles_at_design_speed() {
    let r = ship(Mode::Fixed {
        inputs: Inputs::Ship {
            rps: 1.75,
            rudder_deg: 0.0,
        },
        duration: 4000.0,
    });
    // Start below the design speed: the speed must settle, not just stay.
    let r2 = run(&Request {
        model: ModelKind::Kvlcc2,
        mode: Mode::Fixed {
            inputs: Inputs::Ship {
                rps: 1.75,
                rudder_deg: 0.0,
            },
            duration: 4000.0,
        },
        u0: Some(6.0),
        r0: 0.0,
        dt: None,
    })
    .unwrap_or_else(|e| panic!("{e}"));
    for run in [r, r2] {
        let last = run.samples.last().unwrap_or_else(|| panic!("empty run"));
        let u = f64::from(last.state.twist.u);
        eprintln!(
            "straight run from {}: u = {u:.4} m/s",
            run.samples[0].state.twist.u
        );
        within(u, 7.97, 0.02, "steady speed at 1.75 rps");
        assert_eq!(last.state.pose.y, 0.0);
        assert_eq!(last.state.pose.psi, 0.0);
    }
}

#[test]
fn zigzag_initial_turning_and_20_20_port_first_match_marin() {
    let z10 = zigzag(-10.0);
    within(
        value(z10.t_first_check, "first check"),
        69.8,
        0.20,
        "10/10 time to 1st check",
    );
    let z20 = zigzag(-20.0);
    within(
        value(z20.overshoots[0], "1st overshoot"),
        15.0,
        0.20,
        "20/20 port 1st overshoot",
    );
    within(
        value(z20.overshoots[1], "2nd overshoot"),
        13.5,
        0.20,
        "20/20 port 2nd overshoot",
    );
}

#[test]
fn zigzag_overshoots_known_underprediction() {
    // (first rudder side and angle, index of the overshoot, MARIN value in degrees).
    let cases = [
        (-10.0, 0, 9.3),
        (-10.0, 1, 15.1),
        (10.0, 0, 8.2),
        (20.0, 0, 13.7),
    ];
    for (angle, k, measured) in cases {
        let z = zigzag(angle);
        let o = value(z.overshoots[k], "overshoot");
        eprintln!(
            "{angle:+}/{} overshoot {}: {o:.2}° vs MARIN {measured}°",
            angle.abs(),
            k + 1
        );
        assert!(
            (0.5 * measured..=measured).contains(&o),
            "{angle:+}/{}: overshoot {} = {o:.2}° (MARIN {measured}°)",
            angle.abs(),
            k + 1
        );
    }
}

#[test]
fn zigzag_figures_regression() {
    // This model's figures (dt 1 s; unchanged at dt 0.1 s to 0.01°); a change of the model or
    // of the driver shows up here. (first side/angle, time to 1st check s, overshoots deg).
    let pinned = [
        (10.0, 71.7, [5.01, 13.96]),
        (-10.0, 68.8, [7.16, 8.97]),
        (20.0, 75.5, [10.62, 15.86]),
        (-20.0, 73.9, [13.88, 11.78]),
    ];
    for (angle, t_check, overshoots) in pinned {
        let z = zigzag(angle);
        let t = value(z.t_first_check, "first check");
        assert!((t - t_check).abs() < 0.2, "{angle}: t_check {t}");
        for (k, want) in overshoots.iter().enumerate() {
            let o = value(z.overshoots[k], "overshoot");
            assert!(
                (o - want).abs() < 0.1,
                "{angle}: overshoot {} = {o}, pinned {want}",
                k + 1
            );
        }
        // Overshoots are positive and within IMO MSC.137(76) for L/V ≈ 40 s (10/10: 1st ≤ 20°,
        // 2nd ≤ 40°; 20/20: 1st ≤ 25°).
        let limit = if angle.abs() < 15.0 { 20.0 } else { 25.0 };
        let o1 = value(z.overshoots[0], "1st");
        assert!(o1 > 0.0 && o1 <= limit);
    }
}

#[test]
fn turning_figures_regression() {
    // (rudder, advance m, tactical diameter m, steady diameter m)
    for (angle, adv, td, sd) in [(35.0, 985.5, 995.4, 740.8), (-35.0, 989.1, 990.8, 719.2)] {
        let (t, _) = turning(angle);
        let a = value(t.advance, "advance");
        let d = value(t.tactical_diameter, "tactical diameter");
        let s = value(t.steady_diameter, "steady diameter");
        eprintln!("{angle:+}: advance {a:.1} m, tactical {d:.1} m, steady {s:.1} m");
        assert!((a - adv).abs() < 2.0 && (d - td).abs() < 2.0 && (s - sd).abs() < 2.0);
    }
}

//! The closed loop on the Cortex-M4F: veer-sim's no_std loop (`veer_sim::lines`) with the int8
//! actor over the first scenarios of the embedded `data/point-mass.val`, noiseless and under each
//! noise model, one line each by semihosting; the host prints the same lines with
//! `veer-sim firmware-lines` (`run check` diffs them). Then, as `#` lines after `# end`,
//! instructions per control step (observation + int8 forward, plant step) and the stack
//! high-water mark of one episode. Exit status 0, or non-zero on any error.
//!
//! Run: `cargo closedloop` (= `cargo run --release --bin closedloop`).
#![no_std]
#![no_main]

use core::fmt::Write;
use cortex_m_rt::entry;
use panic_semihosting as _;
use veer_core::episode::Episode;
use veer_firmware::measure::{self, INSTRUCTIONS_PER_TICK};
use veer_firmware::{out, println, ACTOR_Q8};
use veer_sim::closed_loop;
use veer_sim::embedded::VALIDATION;
use veer_sim::lines::{self, SCENARIOS, SEED};
use veer_sim::sensor::SensorNoise;

/// One output line, sent whole to semihosting.
struct Line {
    buf: [u8; 128],
    len: usize,
}

impl Write for Line {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        let end = self.len + s.len();
        let dst = self.buf.get_mut(self.len..end).ok_or(core::fmt::Error)?;
        dst.copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

#[entry]
fn main() -> ! {
    let mut cp = cortex_m::Peripherals::take().unwrap_or_else(|| out::exit(2));
    measure::start(&mut cp.SYST);
    let mut line = Line {
        buf: [0; 128],
        len: 0,
    };
    let flush = |l: &mut Line| {
        if let Ok(s) = core::str::from_utf8(&l.buf[..l.len]) {
            out::print(format_args!("{s}"));
        }
        l.len = 0;
    };
    if let Err(e) = lines::write_lines(&ACTOR_Q8.0, VALIDATION, SCENARIOS, &mut line, flush) {
        println!("error: {}", e);
        out::exit(3);
    }

    // Scenario 0, noiseless: instructions per control step, by part.
    let header = lines::point_mass_file(VALIDATION).unwrap_or_else(|_| out::exit(5));
    let controller = lines::controller(&ACTOR_Q8.0, &header).unwrap_or_else(|_| out::exit(4));
    let scenario = lines::record(VALIDATION, &header, 0)
        .ok()
        .and_then(|r| r.scenario().ok())
        .unwrap_or_else(|| out::exit(6));
    let mut episode = Episode::new(*controller.model(), &scenario);
    let (mut decide, mut plant, mut steps) = (0u32, 0u32, 0u32);
    loop {
        let t0 = cortex_m::peripheral::SYST::get_current();
        let action = controller
            .action(episode.agent(), &episode.obstacles())
            .unwrap_or_else(|_| out::exit(7));
        let t1 = cortex_m::peripheral::SYST::get_current();
        let tr = episode.step(action).unwrap_or_else(|_| out::exit(8));
        let t2 = cortex_m::peripheral::SYST::get_current();
        decide += t0.wrapping_sub(t1) & 0x00ff_ffff;
        plant += t1.wrapping_sub(t2) & 0x00ff_ffff;
        steps += 1;
        if tr.outcome.is_some() {
            break;
        }
    }
    let per = |ticks: u32| ticks * INSTRUCTIONS_PER_TICK / steps.max(1);
    println!(
        "# scenario 0, noiseless, {} control steps: {} instructions per step = observation + int8 forward {} + plant step {}",
        steps,
        per(decide + plant),
        per(decide),
        per(plant)
    );
    let mut whole = 0u32;
    let ticks = measure::ticks(1, || {
        whole = closed_loop::run_quiet(&controller, &scenario, &SensorNoise::NONE, SEED, 0)
            .map_or(0, |r| r.actions_taken);
    });
    println!(
        "# scenario 0 through closed_loop::run_quiet: {} instructions per control step (sensor and episode bookkeeping included)",
        ticks * INSTRUCTIONS_PER_TICK / whole.max(1)
    );
    let noise = SensorNoise::multiplicative(0.1).unwrap_or_else(|_| out::exit(9));
    let s0 = measure::stack_use(|| {
        let _ = closed_loop::run_quiet(&controller, &scenario, &SensorNoise::NONE, SEED, 0);
    });
    let s1 = measure::stack_use(|| {
        let _ = closed_loop::run_quiet(&controller, &scenario, &noise, SEED, 0);
    });
    println!(
        "# stack high-water mark of one episode: {} bytes noiseless, {} bytes multiplicative",
        s0, s1
    );
    out::exit(0)
}

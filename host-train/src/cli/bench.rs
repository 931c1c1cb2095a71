//! `veer-train bench`: TD3 training speed on this machine.

use anyhow::Result;
use clap::Args;
use veer_host::outln;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Environment steps to time (after the 5000 warm-up steps; at least 1).
    #[arg(long, default_value_t = 20_000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Threads of the update: 1, or 2 (the twin critics in parallel; bit-identical).
    #[arg(long, default_value_t = 1)]
    threads: usize,
}

pub(super) fn bench(a: BenchArgs) -> Result<()> {
    // Figures carry across machines only as ratios: name the machine next to them.
    let cpu = crate::bench::cpu_model();
    let load = || {
        std::fs::read_to_string("/proc/loadavg")
            .ok()
            .and_then(|l| l.split_whitespace().next().map(str::to_string))
            .unwrap_or_else(|| "?".into())
    };
    outln!("CPU: {cpu}; load average {} at start", load());
    let hp = crate::td3::Hyperparameters::default();
    let r = crate::bench::bench_steps_per_second(a.steps, hp.clone(), a.seed, a.threads)?;
    outln!(
        "{} env steps ({} updates, {} episodes) on {} thread(s) in {:.2} s: {:.0} env steps/s with one update per step; update {:.1} µs",
        r.steps,
        r.updates,
        r.episodes,
        a.threads,
        r.seconds,
        r.steps_per_second(),
        r.update_micros()
    );
    let obs = veer_core::observation::Observation::len_for(
        &veer_core::dynamics::PointMass::default().preset,
    );
    let update_rate = crate::bench::update_macs(obs, &hp) / r.update_micros() / 1e3;
    match crate::bench::kernel_rates() {
        Some(k) => {
            let share = |x: f64| 100.0 * x / k.peak;
            outln!(
                "FMA peak of this core {:.1} GMAC/s (register-only burst); GEMM 128x128x32, hot: forward {:.1} ({:.0} %), input gradient {:.1} ({:.0} %), weight gradient {:.1} ({:.0} %); the whole update {:.1} GMAC/s ({:.0} % of peak{})",
                k.peak,
                k.forward,
                share(k.forward),
                k.input_grad,
                share(k.input_grad),
                k.weight_grad,
                share(k.weight_grad),
                update_rate,
                share(update_rate),
                if a.threads > 1 { " of one core" } else { "" }
            );
            outln!(
                "FMA peak of two threads at once {:.1} GMAC/s = {:.2}x one thread: the ceiling of a two-thread speed-up of FMA-bound work on this machine",
                k.peak_two_threads,
                k.peak_two_threads / k.peak
            );
        }
        None => {
            outln!("the whole update {update_rate:.1} GMAC/s (no AVX2+FMA: no peak to compare)")
        }
    }
    outln!("load average {} at end", load());
    Ok(())
}

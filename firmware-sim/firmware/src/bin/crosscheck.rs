//! The host cross-check: both actors on 1000 deterministic observations, one line each.
//!
//! Line format (the host's `fw-lines` prints the same; see `veer_firmware::obs` for the inputs):
//! `k q0 q1 f0 f1` with k the index (decimal) and the int8 actor's and the f32 actor's two
//! outputs as f32 bits in hex (8 digits). First line `# veer crosscheck n=1000`, last `# end`.
//! Always plain text, also with the `defmt` feature. Run: `cargo crosscheck`.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use panic_semihosting as _;
use veer_core::policy::actor::Actor;
use veer_core::policy::quantized::QuantizedActor;
use veer_firmware::obs::Observations;
use veer_firmware::{out, println, ACTOR_F32, ACTOR_Q8};

/// Observations in the cross-check.
const N: usize = 1000;

#[entry]
fn main() -> ! {
    let q = QuantizedActor::from_bytes(&ACTOR_Q8.0).unwrap_or_else(|_| out::exit(3));
    let f = Actor::from_bytes(&ACTOR_F32.0).unwrap_or_else(|_| out::exit(4));
    let n = q.weights().input_len();
    if f.weights().widths().first() != Some(&(n as u16)) || n > 256 {
        out::exit(5);
    }
    let mut buf = [0.0f32; 256];
    let obs = &mut buf[..n];
    let mut gen = Observations::new();
    println!("# veer crosscheck n={}", N);
    for k in 0..N {
        gen.fill(obs);
        let (mut a, mut b) = ([0.0f32; 2], [0.0f32; 2]);
        if q.forward(obs, &mut a).is_err() || f.forward(obs, &mut b).is_err() {
            out::exit(6);
        }
        println!(
            "{} {:08x} {:08x} {:08x} {:08x}",
            k,
            a[0].to_bits(),
            a[1].to_bits(),
            b[0].to_bits(),
            b[1].to_bits()
        );
    }
    println!("# end");
    out::exit(0)
}

//! One actor call on the host, timed robustly on a shared machine: the shipped point-mass actor,
//! f32 `Actor`, int8 `QuantizedActor` and the int8 128 × 128 kernel alone, each in 400 batches of
//! 1000 calls over 64 observation-like vectors (those of `cargo bench -p veer-train --bench
//! policy`). Prints per call the minimum over the batches (the batch the other tenants disturbed
//! least: on an idle machine it is within a few % of criterion's median), the 10th percentile
//! and the median.
//!
//! `cargo run --release -p veer-core --example actor_timing [f32|int8|kernel]`

use std::hint::black_box;
use std::time::Instant;
use veer_core::policy::actor::Actor;
use veer_core::policy::kernel::dot_rows;
use veer_core::policy::quantized::QuantizedActor;

const F32: &[u8] = include_bytes!("../../data/point-mass.actor.veer");
const Q8: &[u8] = include_bytes!("../../data/point-mass.actor.q8");
const BATCHES: usize = 400;
const CALLS: usize = 1000;

fn measure(name: &str, mut call: impl FnMut(usize) -> f32) {
    let mut per_call: Vec<f64> = (0..BATCHES)
        .map(|_| {
            let start = Instant::now();
            let mut sink = 0.0;
            for k in 0..CALLS {
                sink += call(k);
            }
            black_box(sink);
            start.elapsed().as_nanos() as f64 / CALLS as f64
        })
        .collect();
    per_call.sort_by(f64::total_cmp);
    println!(
        "{name}: min {:.0} ns, p10 {:.0} ns, median {:.0} ns",
        per_call[0],
        per_call[BATCHES / 10],
        per_call[BATCHES / 2]
    );
}

fn main() {
    let obs: Vec<[f32; 20]> = (0..64)
        .map(|k| core::array::from_fn(|i| ((k * 20 + i) as f32 * 0.618).sin() * 4.0))
        .collect();
    let f = Actor::from_bytes(F32).expect("shipped f32 actor");
    let q = QuantizedActor::from_bytes(Q8).expect("shipped int8 actor");
    let only = std::env::args().nth(1);
    let run = |name: &str| only.as_deref().is_none_or(|o| o == name);
    if run("f32") {
        measure("f32", |k| {
            let mut y = [0.0; 2];
            let _ = f.forward(black_box(&obs[k % 64]), &mut y);
            y[0]
        });
    }
    if run("int8") {
        measure("int8", |k| {
            let mut y = [0.0; 2];
            let _ = q.forward(black_box(&obs[k % 64]), &mut y);
            y[0]
        });
    }
    if let (true, Some(layer)) = (run("kernel"), q.weights().layer(1)) {
        let x = [1234i16; 128];
        let mut acc = [0i32; 128];
        measure("int8-kernel-128x128", |_| {
            dot_rows(layer.packed(), black_box(&x), &mut acc);
            acc[0] as f32
        });
    }
}

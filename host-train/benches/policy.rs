//! One actor call, three ways, on the shipped point-mass actor: veer-core's f32 `Actor`, its int8
//! `QuantizedActor`, and tract-onnx on the same actor exported to ONNX (batch 1).
//!
//! `cargo bench -p veer-train --bench policy`. Figures and the machine: docs/quantization.md.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use veer_core::policy::actor::Actor;
use veer_core::policy::quantized::QuantizedActor;
use veer_train::export::onnx::{export, TractActor};
use veer_train::export::ActorParams;

const F32: &[u8] = include_bytes!("../../data/point-mass.actor.veer");
const Q8: &[u8] = include_bytes!("../../data/point-mass.actor.q8");

/// 64 observation-like vectors (bounded, varied) to cycle through.
fn observations() -> Vec<[f32; 20]> {
    (0..64)
        .map(|k| core::array::from_fn(|i| ((k * 20 + i) as f32 * 0.618).sin() * 4.0))
        .collect()
}

fn policy(c: &mut Criterion) {
    let obs = observations();
    let f = Actor::from_bytes(F32).expect("shipped f32 actor");
    let q = QuantizedActor::from_bytes(Q8).expect("shipped int8 actor");
    let onnx = export(&ActorParams::from_weights_file(F32).expect("f32 actor")).expect("onnx");
    let tract = TractActor::new(&onnx, 20, 1).expect("tract plan");
    let mut g = c.benchmark_group("policy");
    let mut k = 0;
    g.bench_function("f32", |b| {
        b.iter(|| {
            k = (k + 1) % obs.len();
            let mut y = [0.0; 2];
            let _ = f.forward(black_box(&obs[k]), &mut y);
            y
        })
    });
    g.bench_function("int8", |b| {
        b.iter(|| {
            k = (k + 1) % obs.len();
            let mut y = [0.0; 2];
            let _ = q.forward(black_box(&obs[k]), &mut y);
            y
        })
    });
    // The int8 kernel alone on the 128 × 128 layer.
    if let Some(layer) = q.weights().layer(1) {
        let x = [1234i16; 128];
        let mut acc = [0i32; 128];
        g.bench_function("int8-kernel-128x128", |b| {
            b.iter(|| {
                veer_core::policy::kernel::dot_rows(layer.packed(), black_box(&x), &mut acc);
                acc[0]
            })
        });
    }
    g.bench_function("tract-onnx", |b| {
        b.iter(|| {
            k = (k + 1) % obs.len();
            tract.run(black_box(&obs[k])).map(|v| v[0]).unwrap_or(0.0)
        })
    });
    g.finish();
}

criterion_group!(benches, policy);
criterion_main!(benches);

//! Criterion benchmarks of the TD3 learner at the paper's sizes (obs 20, 2×128 hidden, batch 32).
//!
//! `cargo bench -p veer-train --bench td3`. Besides criterion's figures for one `update()` (on
//! each instruction set), `explore` and the kernels' main shapes, it prints the environment
//! steps per second of the full training loop (`veer_train::bench::bench_steps_per_second`).
//! Figures and the machine: docs/td3.md.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use veer_train::bench::{bench_steps_per_second, GemmFixture};
use veer_train::td3::adam::{Adam, AdamConfig};
use veer_train::td3::kernels::{self, AdamOut, Isa, Out};
use veer_train::td3::{Hyperparameters, Td3};

const OBS: usize = 20;

/// An agent past its warm-up with a buffer of 10 000 random transitions.
fn warm_agent(isa: Isa) -> Td3 {
    let mut agent = Td3::with_isa(OBS, Hyperparameters::default(), 1, isa).expect("valid");
    let mut s: Vec<f32> = (0..OBS).map(|i| (i as f32 * 0.37).sin()).collect();
    for t in 0..10_000u32 {
        let a = agent.explore(&s);
        let s2: Vec<f32> = s
            .iter()
            .map(|x| (x * 1.7 + a[0] * 0.3 + 0.1).sin())
            .collect();
        agent.store(&s, a, if t % 97 == 0 { 1.0 } else { 0.0 }, &s2, t % 97 == 0);
        s = s2;
    }
    agent
}

fn update(c: &mut Criterion) {
    for (name, isa) in [("avx2", Isa::Avx2Fma), ("portable", Isa::Portable)] {
        if isa.supported() != isa {
            continue;
        }
        let mut agent = warm_agent(isa);
        c.bench_function(&format!("td3/update/{name}"), |b| {
            b.iter(|| black_box(agent.update()))
        });
    }
    let mut agent = warm_agent(Isa::detect());
    let obs: Vec<f32> = (0..OBS).map(|i| (i as f32).cos()).collect();
    c.bench_function("td3/explore", |b| b.iter(|| agent.explore(black_box(&obs))));
    c.bench_function("td3/act", |b| b.iter(|| agent.act(black_box(&obs))));
}

/// The GEMM shapes of one update, on the detected instruction set.
fn shapes(c: &mut Criterion) {
    let isa = Isa::detect();
    let f = GemmFixture::new();
    let (h, bsz) = (f.h, f.bsz);
    let mut out = vec![0.0f32; h * h];
    for (name, g) in [
        ("forward", f.forward()),
        ("input-grad", f.input_grad()),
        ("weight-grad", f.weight_grad()),
    ] {
        c.bench_function(&format!("gemm/{name}-128x128x32"), |b| {
            b.iter(|| {
                kernels::gemm(
                    isa,
                    black_box(&g),
                    Out::Store {
                        c: &mut out,
                        ldc: g.n,
                    },
                )
            })
        });
    }
    // The same product with the fused Adam epilogue (the critic's 128 × 128 weight step; hot
    // caches, past t = 16 628 so the bias-correction division is skipped, as in most of a run).
    let mut opt = Adam::new(
        h * h,
        AdamConfig {
            lr: 1e-4,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        },
    );
    opt.t = 20_000;
    let (g, x) = (f.weight_grad(), &f.x);
    let mut p = f.w.clone();
    c.bench_function("gemm/weight-grad-adam-128x128x32", |b| {
        b.iter(|| {
            let step = opt.begin_step();
            kernels::gemm(
                isa,
                black_box(&g),
                Out::Adam(AdamOut {
                    p: &mut p,
                    m: &mut opt.m,
                    v: &mut opt.v,
                    step,
                    target: None,
                }),
            )
        })
    });
    let mut t = vec![0.0f32; h * bsz];
    c.bench_function("transpose-128x32", |b| {
        b.iter(|| kernels::transpose(isa, black_box(x), h, bsz, &mut t))
    });
    let mut sums = vec![0.0f32; h];
    c.bench_function("transpose-row-sums-128x32", |b| {
        b.iter(|| kernels::transpose_row_sums(isa, black_box(x), h, bsz, &mut t, &mut sums))
    });
}

fn full_loop(_c: &mut Criterion) {
    let hp = Hyperparameters::default();
    match bench_steps_per_second(3000, hp, 1, 1) {
        Ok(r) => println!(
            "td3/loop: {:.0} env steps/s (update {:.1} µs, act+env+store {:.1} µs, {} steps, {} episodes)",
            r.steps_per_second(),
            r.update_micros(),
            r.rest_micros(),
            r.steps,
            r.episodes
        ),
        Err(e) => println!("td3/loop failed: {e}"),
    }
}

criterion_group!(benches, full_loop, update, shapes);
criterion_main!(benches);

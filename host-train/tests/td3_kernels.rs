//! The AVX2+FMA kernels against the portable fallback on random shapes (ragged ones included).

use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use veer_train::td3::adam::{Adam, AdamConfig, Soft};
use veer_train::td3::kernels::{self, AdamOut, Gemm, Init, Isa, Out, Post};

fn uniform(rng: &mut ChaCha8Rng, n: usize) -> Vec<f32> {
    (0..n)
        .map(|_| (rng.next_u32() >> 8) as f32 / 16_777_216.0 * 2.0 - 1.0)
        .collect()
}

fn pick(rng: &mut ChaCha8Rng, hi: u32) -> usize {
    1 + (rng.next_u32() % hi) as usize
}

fn simd() -> bool {
    let ok = Isa::detect() == Isa::Avx2Fma;
    if !ok {
        eprintln!("no AVX2+FMA on this CPU: comparing portable with itself");
    }
    ok
}

/// Relative closeness for sums of k products of values in [−1, 1]: FMA and unfused sums differ
/// by at most about k·ε·Σ|terms| ≤ k²·6e-8; allow 1e-5 on top of a k·2e-6 absolute slack.
fn close(a: f32, b: f32, k: usize) -> bool {
    (a - b).abs() <= 2e-6 * k as f32 + 1e-5 * b.abs()
}

#[test]
fn gemm_store_matches_portable_on_random_shapes() {
    let _ = simd();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for case in 0..300 {
        let (m, n, k) = (pick(&mut rng, 40), pick(&mut rng, 70), pick(&mut rng, 60));
        // Three layouts of A: row-major, column-major, padded rows.
        let (a_rs, a_cs, a_len) = match case % 3 {
            0 => (k, 1, m * k),
            1 => (1, m, m * k),
            _ => (k + 3, 1, m * (k + 3)),
        };
        let ldb = n + (case % 4);
        let ldc = n + (case % 5);
        let a = uniform(&mut rng, a_len);
        let b = uniform(&mut rng, k * ldb);
        let bias = uniform(&mut rng, m);
        let mask = uniform(&mut rng, m * ldc);
        let init = if case % 2 == 0 {
            Init::Zero
        } else {
            Init::RowBias(&bias)
        };
        let post = match case % 3 {
            0 => Post::None,
            1 => Post::Relu,
            _ => Post::ReluMask {
                mask: &mask,
                ld: ldc,
            },
        };
        let g = Gemm {
            m,
            n,
            k,
            a: &a,
            a_rs,
            a_cs,
            b: &b,
            ldb,
            init,
            post,
        };
        let mut c_fast = vec![9.0f32; m * ldc];
        let mut c_ref = c_fast.clone();
        kernels::gemm(
            Isa::Avx2Fma,
            &g,
            Out::Store {
                c: &mut c_fast,
                ldc,
            },
        );
        kernels::gemm(Isa::Portable, &g, Out::Store { c: &mut c_ref, ldc });
        for r in 0..m {
            for j in 0..ldc {
                let (x, y) = (c_fast[r * ldc + j], c_ref[r * ldc + j]);
                if j >= n {
                    assert_eq!(x, 9.0, "case {case}: wrote outside C at ({r}, {j})");
                } else {
                    assert!(
                        close(x, y, k),
                        "case {case} {m}x{n}x{k}: ({r},{j}) {x} vs {y}"
                    );
                }
            }
        }
    }
}

#[test]
fn gemm_adam_epilogue_matches_portable_bit_for_bit_given_the_same_gradient() {
    // With k = 1 and A = 1 the accumulator is exactly B (no rounding in either path), so the
    // fused Adam and soft update must agree bit for bit with the scalar formula.
    let _ = simd();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for case in 0..60 {
        let (m, n) = (pick(&mut rng, 20), pick(&mut rng, 45));
        let grad = uniform(&mut rng, m * n);
        let ones = vec![1.0f32; m];
        let p0 = uniform(&mut rng, m * n);
        let t0 = uniform(&mut rng, m * n);
        let cfg = AdamConfig {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        };
        let mut results = Vec::new();
        for isa in [Isa::Avx2Fma, Isa::Portable] {
            let mut opt = Adam::new(m * n, cfg);
            let (mut p, mut t) = (p0.clone(), t0.clone());
            for step in 0..3 {
                let s = opt.begin_step();
                // Row r of the gradient through a 1-row product: C(r, j) = 1·grad[r·n + j].
                for r in 0..m {
                    let gr = Gemm {
                        m: 1,
                        n,
                        k: 1,
                        a: &ones,
                        a_rs: 1,
                        a_cs: 1,
                        b: &grad[r * n..(r + 1) * n],
                        ldb: n,
                        init: Init::Zero,
                        post: if case % 2 == 0 {
                            Post::None
                        } else {
                            Post::Relu
                        },
                    };
                    let target =
                        (step == 1).then_some((&mut t[r * n..(r + 1) * n], Soft::new(0.01)));
                    kernels::gemm(
                        isa,
                        &gr,
                        Out::Adam(AdamOut {
                            p: &mut p[r * n..(r + 1) * n],
                            m: &mut opt.m[r * n..(r + 1) * n],
                            v: &mut opt.v[r * n..(r + 1) * n],
                            step: s,
                            target,
                        }),
                    );
                }
            }
            results.push((p, t, opt.m, opt.v));
        }
        let bits = |v: &Vec<f32>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let (a, b) = (&results[0], &results[1]);
        assert_eq!(bits(&a.0), bits(&b.0), "case {case}: params");
        assert_eq!(bits(&a.1), bits(&b.1), "case {case}: targets");
        assert_eq!(bits(&a.2), bits(&b.2), "case {case}: m");
        assert_eq!(bits(&a.3), bits(&b.3), "case {case}: v");
    }
}

#[test]
fn transpose_matches_portable_exactly() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..100 {
        let (r, c) = (pick(&mut rng, 70), pick(&mut rng, 70));
        let src = uniform(&mut rng, r * c);
        let mut d1 = vec![0.0; r * c];
        let mut d2 = vec![0.0; r * c];
        kernels::transpose(Isa::Avx2Fma, &src, r, c, &mut d1);
        kernels::transpose(Isa::Portable, &src, r, c, &mut d2);
        assert_eq!(d1, d2);
        for i in 0..r {
            for j in 0..c {
                assert_eq!(d1[j * r + i], src[i * c + j]);
            }
        }
    }
}

#[test]
fn axpy_rows_is_bit_identical_across_isas() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    for _ in 0..100 {
        let (k, n) = (pick(&mut rng, 40), pick(&mut rng, 140));
        let x = uniform(&mut rng, k);
        let w = uniform(&mut rng, k * n);
        let y0 = uniform(&mut rng, n);
        let (mut y1, mut y2) = (y0.clone(), y0.clone());
        kernels::axpy_rows(Isa::Avx2Fma, &x, &w, &mut y1);
        kernels::axpy_rows(Isa::Portable, &x, &w, &mut y2);
        assert_eq!(
            y1.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            y2.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}

#[test]
fn adam_epilogue_stays_bit_identical_where_the_bias_correction_reaches_one() {
    // √(1−0.999ᵗ) rounds to 1.0f32 from t = 16 628 on, where both paths skip the division.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let n = 37;
    let grad = uniform(&mut rng, n);
    let p0 = uniform(&mut rng, n);
    let cfg = AdamConfig {
        lr: 1e-4,
        beta1: 0.9,
        beta2: 0.999,
        eps: 1e-8,
    };
    let ones = [1.0f32];
    let mut out = Vec::new();
    for isa in [Isa::Avx2Fma, Isa::Portable] {
        let mut opt = Adam::new(n, cfg);
        opt.t = 16_624;
        opt.v.iter_mut().for_each(|v| *v = 0.01);
        let mut p = p0.clone();
        let mut seen = Vec::new();
        for _ in 0..8 {
            let s = opt.begin_step();
            seen.push(s.bc2_sqrt == 1.0);
            let g = Gemm {
                m: 1,
                n,
                k: 1,
                a: &ones,
                a_rs: 1,
                a_cs: 1,
                b: &grad,
                ldb: n,
                init: Init::Zero,
                post: Post::None,
            };
            let o = AdamOut {
                p: &mut p,
                m: &mut opt.m,
                v: &mut opt.v,
                step: s,
                target: None,
            };
            kernels::gemm(isa, &g, Out::Adam(o));
        }
        assert_eq!(seen, [false, false, false, true, true, true, true, true]);
        out.push(p.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    }
    assert_eq!(out[0], out[1]);
}

#[test]
fn transpose_row_sums_is_exact_and_bit_identical_across_isas() {
    // The fused transpose + bias-gradient sum against the plain loops it replaced (transpose,
    // then s = 0.0; s += x in column order), bit for bit, on ragged and blocked shapes.
    let _ = simd();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for case in 0..120 {
        let (r, c) = if case < 4 {
            ([128, 128, 2, 8][case], 32)
        } else {
            (pick(&mut rng, 70), pick(&mut rng, 70))
        };
        let src = uniform(&mut rng, r * c);
        let mut want_t = vec![0.0; r * c];
        kernels::transpose(Isa::Portable, &src, r, c, &mut want_t);
        let want_s: Vec<u32> = (0..r)
            .map(|i| {
                let mut s = 0.0f32;
                for j in 0..c {
                    s += src[i * c + j];
                }
                s.to_bits()
            })
            .collect();
        for isa in [Isa::Avx2Fma, Isa::Portable] {
            let mut d = vec![0.0; r * c];
            let mut sums = vec![f32::NAN; r + 3];
            kernels::transpose_row_sums(isa, &src, r, c, &mut d, &mut sums);
            assert_eq!(d, want_t, "case {case} {isa:?}: transpose");
            let got: Vec<u32> = sums[..r].iter().map(|x| x.to_bits()).collect();
            assert_eq!(got, want_s, "case {case} {isa:?}: sums");
            assert!(
                sums[r..].iter().all(|x| x.is_nan()),
                "case {case}: wrote past rows"
            );
        }
    }
}

#[test]
fn fused_adam_over_whole_tiles_matches_portable_bit_for_bit() {
    // Weight-gradient-shaped products (k = 32 like the batch, several row blocks, 6 × 16 tiles,
    // the 2 × 32 row remainder, ragged columns), with operands that are multiples of 1/8 in
    // [−2, 2]: every partial sum is exact in f32, so FMA and unfused sums agree and the fused
    // Adam + soft update must agree bit for bit across instruction sets and with the scalar
    // formula applied to the stored product.
    let _ = simd();
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let eighths = |rng: &mut ChaCha8Rng, n: usize| -> Vec<f32> {
        (0..n)
            .map(|_| ((rng.next_u32() % 33) as f32 - 16.0) / 8.0)
            .collect()
    };
    let cfg = AdamConfig {
        lr: 1e-3,
        beta1: 0.9,
        beta2: 0.999,
        eps: 1e-8,
    };
    for case in 0..24 {
        let (m, n, k) = if case < 3 {
            ([128, 22, 20][case], 128, 32)
        } else {
            (pick(&mut rng, 40), pick(&mut rng, 150), pick(&mut rng, 40))
        };
        let a = eighths(&mut rng, m * k);
        let b = eighths(&mut rng, k * n);
        let p0 = uniform(&mut rng, m * n);
        let t0 = uniform(&mut rng, m * n);
        let g = Gemm {
            m,
            n,
            k,
            a: &a,
            a_rs: k,
            a_cs: 1,
            b: &b,
            ldb: n,
            init: Init::Zero,
            post: Post::None,
        };
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut results = Vec::new();
        for isa in [Isa::Avx2Fma, Isa::Portable] {
            let mut opt = Adam::new(m * n, cfg);
            let (mut p, mut t) = (p0.clone(), t0.clone());
            for step in 0..3 {
                let s = opt.begin_step();
                let target = (step != 1).then_some((&mut t[..], Soft::new(0.01)));
                let out = Out::Adam(AdamOut {
                    p: &mut p,
                    m: &mut opt.m,
                    v: &mut opt.v,
                    step: s,
                    target,
                });
                kernels::gemm(isa, &g, out);
            }
            results.push((bits(&p), bits(&t), bits(&opt.m), bits(&opt.v)));
        }
        // The scalar reference: the product stored, then Adam and the soft update by hand.
        let mut grad = vec![0.0; m * n];
        kernels::gemm(
            Isa::Portable,
            &g,
            Out::Store {
                c: &mut grad,
                ldc: n,
            },
        );
        let mut opt = Adam::new(m * n, cfg);
        let (mut p, mut t) = (p0.clone(), t0.clone());
        for step in 0..3 {
            opt.step(&mut p, &grad);
            if step != 1 {
                let soft = Soft::new(0.01);
                for (ti, pi) in t.iter_mut().zip(&p) {
                    *ti = veer_train::td3::adam::soft(*pi, *ti, &soft);
                }
            }
        }
        let want = (bits(&p), bits(&t), bits(&opt.m), bits(&opt.v));
        assert_eq!(
            results[0], want,
            "case {case}: AVX2 vs scalar ({m}×{n}, k {k})"
        );
        assert_eq!(
            results[1], want,
            "case {case}: portable vs scalar ({m}×{n}, k {k})"
        );
    }
}

#[test]
fn flush_subnormals_is_scoped_to_its_guard() {
    use std::hint::black_box;
    use veer_train::td3::kernels::FlushSubnormals;
    // 1e-38 · 0.01 = 1e-40 is subnormal (f32's smallest normal is 1.18e-38).
    let product = || black_box(1e-38f32) * black_box(0.01f32);
    let subnormal = f32::from_bits(black_box(1));
    assert!(!FlushSubnormals::active());
    assert!(product() > 0.0 && product() < f32::MIN_POSITIVE);
    {
        let _guard = FlushSubnormals::new();
        if cfg!(target_arch = "x86_64") {
            assert!(FlushSubnormals::active());
            // FTZ: a subnormal result becomes 0; DAZ: a subnormal operand reads as 0.
            assert_eq!(product(), 0.0);
            assert_eq!(black_box(subnormal) * black_box(2.0f32), 0.0);
        }
    }
    assert!(!FlushSubnormals::active());
    assert!(product() > 0.0);
    assert_eq!(black_box(subnormal) * black_box(2.0f32), f32::from_bits(2));
}

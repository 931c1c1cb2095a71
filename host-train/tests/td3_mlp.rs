//! The MLP's gradients against central finite differences in f64, and Adam against PyTorch's
//! formula computed by hand.

use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use veer_train::td3::adam::{self, Adam, AdamConfig, Soft};
use veer_train::td3::kernels::Isa;
use veer_train::td3::mlp::{InputGrad, Learn, Mlp, Mode};

fn uniform(rng: &mut ChaCha8Rng, n: usize) -> Vec<f32> {
    (0..n)
        .map(|_| (rng.next_u32() >> 8) as f32 / 16_777_216.0 * 2.0 - 1.0)
        .collect()
}

/// f64 reference forward of one sample from file-order parameters; also returns the smallest
/// |pre-activation| of the hidden layers (distance to a ReLU kink).
fn forward64(widths: &[usize], tanh: bool, file: &[f64], x: &[f64]) -> (Vec<f64>, f64) {
    let mut a = x.to_vec();
    let mut at = 0;
    let mut kink = f64::INFINITY;
    let last = widths.len() - 2;
    for (l, w) in widths.windows(2).enumerate() {
        let (k, n) = (w[0], w[1]);
        let (wm, b) = (&file[at..at + n * k], &file[at + n * k..at + n * k + n]);
        at += n * k + n;
        let mut y = vec![0.0; n];
        for o in 0..n {
            let mut z = b[o];
            for i in 0..k {
                z += wm[o * k + i] * a[i];
            }
            y[o] = if l == last {
                if tanh {
                    z.tanh()
                } else {
                    z
                }
            } else {
                kink = kink.min(z.abs());
                z.max(0.0)
            };
        }
        a = y;
    }
    (a, kink)
}

/// L = Σ_{samples j, outputs o} c[o·B + j]·y_o(x_j), in f64.
fn loss64(
    widths: &[usize],
    tanh: bool,
    file: &[f64],
    x: &[f64],
    c: &[f64],
    bsz: usize,
) -> (f64, f64) {
    let n0 = widths[0];
    let nl = *widths.last().unwrap();
    let mut total = 0.0;
    let mut kink = f64::INFINITY;
    for j in 0..bsz {
        let xj: Vec<f64> = (0..n0).map(|f| x[f * bsz + j]).collect();
        let (y, k) = forward64(widths, tanh, file, &xj);
        kink = kink.min(k);
        for o in 0..nl {
            total += c[o * bsz + j] * y[o];
        }
    }
    (total, kink)
}

fn check_gradients(widths: &[usize], tanh: bool, bsz: usize, seed: u64, isa: Isa) {
    let mlp = Mlp::new(widths, tanh);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut params = mlp.init(&mut rng);
    let x = uniform(&mut rng, widths[0] * bsz);
    let c = uniform(&mut rng, mlp.outputs() * bsz);
    let file: Vec<f64> = mlp.export(&params).iter().map(|&v| v as f64).collect();
    let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
    let c64: Vec<f64> = c.iter().map(|&v| v as f64).collect();
    let (_, kink) = loss64(widths, tanh, &file, &x64, &c64, bsz);
    let h = 1e-6;
    assert!(
        kink > 100.0 * h,
        "a pre-activation sits on a ReLU kink ({kink}); pick another seed"
    );

    // Analytic gradients (f32) of L: dL/dy = c.
    let mut acts = mlp.acts(bsz);
    mlp.forward(isa, &params, &x, &mut acts);
    let mut ws = mlp.back_ws(bsz);
    let mut grads = vec![0.0f32; mlp.param_len()];
    let mut dx = vec![0.0f32; widths[0] * bsz];
    mlp.backward(
        isa,
        &mut params,
        &x,
        &acts,
        &c,
        &mut ws,
        Mode::Store(&mut grads),
        Some(InputGrad {
            rows: 0..widths[0],
            out: &mut dx,
        }),
    );
    let g_file = mlp.export(&grads);

    // Tolerance: the f32 gradient carries relative rounding of ~1e-6 per accumulated term, the
    // f64 central difference an error of O(h²) + 1e-16/h ≈ 1e-10; 2e-4 absolute on gradients of
    // order 1 (sums over ≤ 9 samples of products of values ≤ 1) leaves a wide margin while
    // still catching any wrong index or missing term (those are off by O(0.01 .. 1)).
    let tol = |fd: f64| 2e-4 + 1e-4 * fd.abs();
    for i in 0..file.len() {
        let mut plus = file.clone();
        let mut minus = file.clone();
        plus[i] += h;
        minus[i] -= h;
        let fd = (loss64(widths, tanh, &plus, &x64, &c64, bsz).0
            - loss64(widths, tanh, &minus, &x64, &c64, bsz).0)
            / (2.0 * h);
        let g = g_file[i] as f64;
        assert!(
            (g - fd).abs() <= tol(fd),
            "{widths:?} param {i}: analytic {g} vs fd {fd}"
        );
    }
    for i in 0..x64.len() {
        let mut plus = x64.clone();
        let mut minus = x64.clone();
        plus[i] += h;
        minus[i] -= h;
        let fd = (loss64(widths, tanh, &file, &plus, &c64, bsz).0
            - loss64(widths, tanh, &file, &minus, &c64, bsz).0)
            / (2.0 * h);
        let g = dx[i] as f64;
        assert!(
            (g - fd).abs() <= tol(fd),
            "{widths:?} input {i}: analytic {g} vs fd {fd}"
        );
    }
}

#[test]
fn gradients_match_finite_differences_tanh_head() {
    for isa in [Isa::Portable, Isa::Avx2Fma] {
        check_gradients(&[5, 9, 11, 2], true, 7, 1, isa);
        check_gradients(&[3, 17, 2], true, 9, 2, isa);
    }
}

#[test]
fn gradients_match_finite_differences_relu_head() {
    for isa in [Isa::Portable, Isa::Avx2Fma] {
        // A 1-wide head (stored untransposed) and a 10-wide one (transposed).
        check_gradients(&[6, 12, 8, 1], false, 5, 3, isa);
        check_gradients(&[4, 9, 10], false, 3, 4, isa);
    }
}

#[test]
fn input_gradient_of_selected_rows_equals_those_rows_of_the_full_one() {
    let mlp = Mlp::new(&[22, 16, 16, 1], false);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut params = mlp.init(&mut rng);
    let bsz = 13;
    let x = uniform(&mut rng, 22 * bsz);
    let dy = uniform(&mut rng, bsz);
    let mut acts = mlp.acts(bsz);
    let isa = Isa::detect();
    mlp.forward(isa, &params, &x, &mut acts);
    let mut ws = mlp.back_ws(bsz);
    let mut full = vec![0.0; 22 * bsz];
    let mut part = vec![0.0; 2 * bsz];
    mlp.backward(
        isa,
        &mut params,
        &x,
        &acts,
        &dy,
        &mut ws,
        Mode::InputOnly,
        Some(InputGrad {
            rows: 0..22,
            out: &mut full,
        }),
    );
    mlp.backward(
        isa,
        &mut params,
        &x,
        &acts,
        &dy,
        &mut ws,
        Mode::InputOnly,
        Some(InputGrad {
            rows: 20..22,
            out: &mut part,
        }),
    );
    assert_eq!(&full[20 * bsz..], &part[..]);
}

#[test]
fn fused_adam_equals_stored_gradient_then_adam_step_bit_for_bit() {
    let mlp = Mlp::new(&[7, 24, 17, 2], true);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let p0 = mlp.init(&mut rng);
    let bsz = 11;
    let x = uniform(&mut rng, 7 * bsz);
    let dy = uniform(&mut rng, 2 * bsz);
    let cfg = AdamConfig {
        lr: 1e-3,
        beta1: 0.9,
        beta2: 0.999,
        eps: 1e-8,
    };
    for isa in [Isa::Portable, Isa::Avx2Fma] {
        let mut acts = mlp.acts(bsz);
        let mut ws = mlp.back_ws(bsz);
        // Reference: gradients stored, then a whole-vector Adam step and soft update.
        let (mut p_ref, mut t_ref) = (p0.clone(), p0.iter().map(|v| v * 0.5).collect::<Vec<_>>());
        let mut opt_ref = Adam::new(p0.len(), cfg);
        // Fused: Adam and the soft update in the kernels' epilogue.
        let (mut p_fused, mut t_fused) = (p_ref.clone(), t_ref.clone());
        let mut opt_fused = Adam::new(p0.len(), cfg);
        let soft = Soft::new(0.05);
        for _ in 0..3 {
            let mut grads = vec![0.0; mlp.param_len()];
            mlp.forward(isa, &p_ref, &x, &mut acts);
            mlp.backward(
                isa,
                &mut p_ref,
                &x,
                &acts,
                &dy,
                &mut ws,
                Mode::Store(&mut grads),
                None,
            );
            opt_ref.step(&mut p_ref, &grads);
            for (t, p) in t_ref.iter_mut().zip(&p_ref) {
                *t = adam::soft(*p, *t, &soft);
            }

            mlp.forward(isa, &p_fused, &x, &mut acts);
            let step = opt_fused.begin_step();
            let learn = Learn {
                m: &mut opt_fused.m,
                v: &mut opt_fused.v,
                step,
                target: Some((&mut t_fused, soft)),
            };
            mlp.backward(
                isa,
                &mut p_fused,
                &x,
                &acts,
                &dy,
                &mut ws,
                Mode::Adam(learn),
                None,
            );
        }
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&p_ref), bits(&p_fused), "{isa:?}: parameters");
        assert_eq!(bits(&t_ref), bits(&t_fused), "{isa:?}: targets");
        assert_eq!(bits(&opt_ref.m), bits(&opt_fused.m), "{isa:?}: m");
        assert_eq!(bits(&opt_ref.v), bits(&opt_fused.v), "{isa:?}: v");
    }
}

/// PyTorch's Adam (single-tensor path) in f64, by hand.
fn torch_adam(p0: f64, grads: &[f64], lr: f64) -> Vec<f64> {
    let (b1, b2, eps) = (0.9f64, 0.999f64, 1e-8f64);
    let (mut p, mut m, mut v) = (p0, 0.0, 0.0);
    let mut out = Vec::new();
    for (t, &g) in grads.iter().enumerate() {
        let t = (t + 1) as f64;
        m = b1 * m + (1.0 - b1) * g;
        v = b2 * v + (1.0 - b2) * g * g;
        let m_hat = m / (1.0 - b1.powf(t));
        let v_hat = v / (1.0 - b2.powf(t));
        p -= lr * m_hat / (v_hat.sqrt() + eps);
        out.push(p);
    }
    out
}

#[test]
fn adam_follows_pytorch_formula() {
    let cfg = AdamConfig {
        lr: 0.01,
        beta1: 0.9,
        beta2: 0.999,
        eps: 1e-8,
    };
    // First step by hand: m̂ = g, v̂ = g², so p₁ = p₀ − lr·g/(|g| + ε).
    let mut opt = Adam::new(1, cfg);
    let mut p = [1.0f32];
    opt.step(&mut p, &[0.5]);
    assert!((p[0] as f64 - (1.0 - 0.01 * 0.5 / (0.5 + 1e-8))).abs() < 1e-7);

    let grads = [0.5, -0.25, 0.125, 2.0, -1e-3, 0.0, 3.0];
    for p0 in [1.0f64, -0.3, 0.0] {
        let want = torch_adam(p0, &grads, 0.01);
        let mut opt = Adam::new(1, cfg);
        let mut p = [p0 as f32];
        for (g, w) in grads.iter().zip(&want) {
            opt.step(&mut p, &[*g as f32]);
            assert!((p[0] as f64 - w).abs() < 2e-7, "{p0}: {} vs {w}", p[0]);
        }
        assert_eq!(opt.t, grads.len() as u64);
    }
    // Tiny gradients: ε dominates the denominator after the square root.
    let mut opt = Adam::new(1, cfg);
    let mut p = [0.0f32];
    opt.step(&mut p, &[1e-9]);
    let want = -0.01 * 1e-9 / (1e-9 + 1e-8);
    assert!((p[0] as f64 - want).abs() < 1e-9, "{} vs {want}", p[0]);
}

#[test]
fn int8_projection_puts_every_row_on_its_own_grid() {
    let net = Mlp::new(&[20, 128, 128, 2], true);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let theta = net.init(&mut rng);
    let mut p = vec![f32::NAN; theta.len()];
    net.project_int8(&theta, &mut p);
    let (file_t, file_p) = (net.export(&theta), net.export(&p));
    let mut at = 0;
    for w in [20usize, 128, 128, 2].windows(2) {
        let (k, n) = (w[0], w[1]);
        for o in 0..n {
            let row = |f: &[f32]| f[at + o * k..at + (o + 1) * k].to_vec();
            let (rt, rp) = (row(&file_t), row(&file_p));
            let max = rt.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            let s = f64::from(max) / 127.0;
            for (t, q) in rt.iter().zip(&rp) {
                let code = f64::from(*q) / s;
                // On the grid, in range, and the nearest grid point to the original weight.
                assert!((code - code.round()).abs() < 1e-4, "code {code}");
                assert!(code.abs() <= 127.0 + 1e-4);
                assert!((f64::from(*t) - f64::from(*q)).abs() <= 0.5 * s * (1.0 + 1e-5));
            }
            // The largest weight is ±127 steps, so the quantizer's scale is the training grid's.
            let pmax = rp.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            assert!((f64::from(pmax) / s - 127.0).abs() < 1e-4);
            // Projecting again lands on the same codes.
            let mut again = vec![0.0; theta.len()];
            net.project_int8(&p, &mut again);
            let ra = row(&net.export(&again));
            for (a, q) in ra.iter().zip(&rp) {
                assert!((f64::from(*a) - f64::from(*q)).abs() <= 1e-6 * s * 127.0);
            }
        }
        // Biases are not quantized here (int32 in the file).
        assert_eq!(
            file_t[at + n * k..at + n * k + n],
            file_p[at + n * k..at + n * k + n]
        );
        at += n * k + n;
    }
}

//! Post-training quantization: an f32 actor ([`ActorParams`]) → veer-core's int8 `VEERQACT`
//! file ([`QuantizedActor`]): int8 weights, int16 activations.
//!
//! The scheme is TFLite's int8 fully-connected one (veer-core `policy::quantized` has the
//! arithmetic):
//! 1. **Calibration.** The f32 actor drives every scenario of a calibration file to its end; every
//!    observation it sees is kept ([`collect_observations`]).
//! 2. **Input scales**, one per feature: sᵢ = min(1.5·max |xᵢ|, 10) / 32767 over the calibration
//!    observations (headroom 1.5, [`HEADROOM`]; a feature that is always 0 gets the observation
//!    bound 10/32767). They are folded into the
//!    first layer: W′_ji = W_ji·sᵢ, so the first layer sees one integer vector of codes.
//! 3. **Weights**, symmetric per output channel: s_w,j = max_i |W′_ji| / 127,
//!    q_ji = round(W′_ji / s_w,j) in [−127, 127].
//! 4. **Hidden activations**, per unit: the f32 forward pass (in f64) over the calibration
//!    observations gives the largest ReLU output m_l,j of unit j of layer l;
//!    s_l,j = 1.5·m_l,j / 65534 with zero point −32767, so the 65535 codes span [0, 1.5·m_l,j]
//!    (headroom for episodes beyond the calibration's) and the clamp at −32767 is the ReLU.
//!    Like the input scales, these are folded into the next layer's weights (W′_kj = W_kj·s_l,j),
//!    so every unit gets the resolution of its own range (one scale per layer lost 0.02 of mean
//!    action accuracy on the shipped actor; see docs/quantization.md).
//! 5. **Weights** of every layer are quantized after that folding, so an accumulator's scale is
//!    its row's weight scale s_w,j alone. **Biases** in i32 at that scale with the input zero
//!    point's term folded in: b_q = round(b / s_w,j) + 32767·Σᵢ q_ji (hidden inputs only). The
//!    weights are rounded by GPTQ ([`gptq`]) rather than to nearest, and each bias absorbs the
//!    mean output error the rounding leaves (bias correction).
//! 6. **Requantization**: M_j = s_w,j / s_l,j as a Q31 multiplier and shift
//!    ([`quantize_multiplier`], TFLite's `QuantizeMultiplier`); the output layer keeps the f32
//!    scale s_w,j and applies tanh in f32.
//!
//! Rounding is half away from zero throughout (`f64::round`), as TFLite's converter does.

use crate::export::ActorParams;
use anyhow::{bail, Context, Result};
use veer_core::controller::Controller;
use veer_core::dynamics::Dynamics;
use veer_core::observation::Observation;
use veer_core::observation::FEATURE_BOUND;
use veer_core::policy::quantized::{self, LayerParams, QuantizedActor, ACT_MAX, HIDDEN_ZERO_POINT};
use veer_core::policy::Policy;
use veer_core::scenario::Scenario;
use veer_sim::sensor::SensorNoise;

/// Calibration observations, row-major (`len / n_in` observations of `n_in` features).
#[derive(Debug, Clone, PartialEq)]
pub struct Observations {
    /// Features per observation.
    pub n_in: usize,
    /// The values.
    pub values: Vec<f32>,
}

impl Observations {
    /// Number of observations.
    pub fn len(&self) -> usize {
        self.values.len() / self.n_in.max(1)
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Observation k.
    pub fn get(&self, k: usize) -> &[f32] {
        &self.values[k * self.n_in..(k + 1) * self.n_in]
    }

    /// All observations in order.
    pub fn iter(&self) -> impl Iterator<Item = &[f32]> {
        self.values.chunks_exact(self.n_in.max(1))
    }
}

/// Plays every scenario to its end under `policy` (veer's closed loop, no noise) and returns
/// every observation the policy saw, in scenario order then step order (deterministic whatever
/// the thread count).
pub fn collect_observations<P: Policy + Sync, D: Dynamics + Clone + Sync>(
    model: &D,
    scenarios: &[Scenario],
    policy: &P,
) -> Result<Observations> {
    let controller = Controller::new(policy, model.clone())?;
    let preset = *model.preset();
    // Without noise the controller's input is the observation of the true own state among the
    // measured (= true) obstacles (`Controller::action`): rebuilt here from what the loop shows.
    let runs = veer_sim::batch::run_all(
        &controller,
        scenarios,
        &SensorNoise::NONE,
        0,
        |_, step, seen: &mut Vec<f32>| {
            if step.action.is_some() {
                if let Ok(obs) = Observation::build(&preset, step.agent, step.measured) {
                    seen.extend_from_slice(obs.as_slice());
                }
            }
        },
    )?;
    Ok(Observations {
        n_in: policy.input_len(),
        values: runs.into_iter().flat_map(|(_, seen)| seen).collect(),
    })
}

/// TFLite's `QuantizeMultiplier`: (M, shift) with scale = M·2^(shift−31), M in [2³⁰, 2³¹).
/// Scales that are not finite and positive give (0, 0); shifts are clamped to −31 ..= 30 (a
/// smaller scale rounds to (0, 0), a larger one is refused by the caller).
pub fn quantize_multiplier(scale: f64) -> (i32, i32) {
    if !(scale.is_finite() && scale > 0.0) {
        return (0, 0);
    }
    // frexp: scale = q·2^e with q in [0.5, 1).
    let mut e = scale.log2().floor() as i32 + 1;
    let mut q = scale / 2f64.powi(e);
    while q >= 1.0 {
        q /= 2.0;
        e += 1;
    }
    while q < 0.5 {
        q *= 2.0;
        e -= 1;
    }
    let mut m = (q * 2f64.powi(31)).round() as i64;
    if m == 1 << 31 {
        m /= 2;
        e += 1;
    }
    if e < -31 {
        return (0, 0);
    }
    (m as i32, e.min(30))
}

/// The f64 forward pass, returning every layer's output (ReLU applied to the hidden ones, the last
/// before tanh).
fn forward_f64(actor: &ActorParams, obs: &[f32]) -> Vec<Vec<f64>> {
    let n = actor.widths.len() - 1;
    let mut x: Vec<f64> = obs.iter().map(|&v| f64::from(v)).collect();
    let mut outs = Vec::with_capacity(n);
    for l in 0..n {
        let (w, b) = actor.layer(l);
        let y: Vec<f64> = b
            .iter()
            .enumerate()
            .map(|(j, &bj)| {
                let row = &w[j * x.len()..(j + 1) * x.len()];
                let z = f64::from(bj)
                    + row
                        .iter()
                        .zip(&x)
                        .map(|(&wi, xi)| f64::from(wi) * xi)
                        .sum::<f64>();
                if l + 1 < n {
                    z.max(0.0)
                } else {
                    z
                }
            })
            .collect();
        outs.push(y.clone());
        x = y;
    }
    outs
}

/// Quantizes `actor` with ranges calibrated on `calibration`; returns the `VEERQACT` bytes.
pub fn quantize(actor: &ActorParams, calibration: &Observations) -> Result<Vec<u8>> {
    actor.validate()?;
    let n_layers = actor.widths.len() - 1;
    if n_layers < 2 {
        bail!("the int8 format needs at least one hidden layer");
    }
    let n_in = usize::from(actor.widths[0]);
    if calibration.n_in != n_in || calibration.is_empty() {
        bail!(
            "calibration has {} observations of {} features; the actor takes {n_in}",
            calibration.len(),
            calibration.n_in
        );
    }
    // Input ranges per feature and hidden ranges per unit.
    let mut in_max = vec![0.0f64; n_in];
    let mut hidden_max: Vec<Vec<f64>> = (1..n_layers)
        .map(|l| vec![0.0; usize::from(actor.widths[l])])
        .collect();
    for obs in calibration.iter() {
        for (m, &v) in in_max.iter_mut().zip(obs) {
            *m = m.max(f64::from(v).abs());
        }
        for (ms, y) in hidden_max.iter_mut().zip(forward_f64(actor, obs)) {
            for (m, v) in ms.iter_mut().zip(y) {
                *m = m.max(v);
            }
        }
    }
    // A quantization-aware actor gets one scale per layer input: per-feature or per-unit scales
    // would be folded into its weights and move them off the grid they were trained on.
    if on_int8_grid(actor) {
        let widest = |m: &[f64]| m.iter().fold(0.0f64, |a, &b| a.max(b));
        let all = widest(&in_max);
        in_max.fill(all);
        for ms in &mut hidden_max {
            let all = widest(ms);
            ms.fill(all);
        }
    }
    let bound = f64::from(FEATURE_BOUND);
    let input_scales: Vec<f64> = in_max
        .iter()
        .map(|&m| {
            if m > 0.0 {
                (HEADROOM * m).min(bound) / f64::from(ACT_MAX)
            } else {
                bound / f64::from(ACT_MAX)
            }
        })
        .collect();
    // s_l,j: the real value of one code step of unit j of hidden layer l. A unit that never fires
    // on the calibration set gets 0: its multiplier is 0, so its code is always the zero point
    // (real 0), and its weights in the next layer fold to 0 instead of dominating their rows'
    // scales (a scale of 1 there once cost most of the accuracy).
    let act_scales: Vec<Vec<f64>> = hidden_max
        .iter()
        .map(|ms| {
            ms.iter()
                .map(|&m| {
                    if m > 0.0 {
                        HEADROOM * m / (2.0 * f64::from(ACT_MAX))
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();

    // Every layer's f64 inputs on an evenly spaced subsample of the calibration observations:
    // the data of GPTQ's Hessians and of the bias correction.
    let stride = calibration.len().div_ceil(GPTQ_SAMPLES).max(1);
    let inputs: Vec<Vec<Vec<f64>>> = calibration
        .iter()
        .step_by(stride)
        .map(|obs| {
            let mut layer_in = vec![obs.iter().map(|&v| f64::from(v)).collect::<Vec<_>>()];
            let outs = forward_f64(actor, obs);
            layer_in.extend(outs.into_iter().take(n_layers - 1));
            layer_in
        })
        .collect();

    let mut quantized_in: Vec<Vec<f64>> = inputs.iter().map(|x| x[0].clone()).collect();
    let mut q_weights = Vec::with_capacity(n_layers);
    let mut q_bias = Vec::with_capacity(n_layers);
    let mut requant = Vec::with_capacity(n_layers);
    let mut out_scale = Vec::new();
    for l in 0..n_layers {
        let (w, b) = actor.layer(l);
        let cols = usize::from(actor.widths[l]);
        let rows = usize::from(actor.widths[l + 1]);
        // The scale of each input code: folded into the weights, so the accumulator's scale is
        // the row's weight scale alone, and the kernel's inputs are the real inputs / scale.
        let in_scales: &[f64] = if l == 0 {
            &input_scales
        } else {
            &act_scales[l - 1]
        };
        let folded: Vec<f64> = (0..rows * cols)
            .map(|k| f64::from(w[k]) * in_scales[k % cols])
            .collect();
        // The quantized model's own input codes for this layer (upstream rounding included), so
        // GPTQ and the bias correction also absorb the errors of the layers before.
        let codes: Vec<Vec<f64>> = quantized_in
            .iter()
            .map(|x| {
                x.iter()
                    .zip(in_scales)
                    .map(|(v, s)| if *s > 0.0 { (v / s).round() } else { 0.0 })
                    .collect()
            })
            .collect();
        let row_scale: Vec<f64> = (0..rows)
            .map(|j| {
                let s = int8_step(folded[j * cols..(j + 1) * cols].iter().copied());
                if s > 0.0 {
                    s
                } else {
                    1.0
                }
            })
            .collect();
        let qw = gptq(&folded, rows, cols, &row_scale, &codes);
        // Bias correction: the mean gap between the f32 layer on the f32 inputs and the quantized
        // layer on the quantized inputs.
        let mut correction = vec![0.0f64; rows];
        for (u, x) in codes.iter().zip(&inputs) {
            for (j, c) in correction.iter_mut().enumerate() {
                let row = j * cols..(j + 1) * cols;
                let exact: f64 = w[row.clone()]
                    .iter()
                    .zip(&x[l])
                    .map(|(&wi, xi)| f64::from(wi) * xi)
                    .sum();
                let rounded: f64 = qw[row]
                    .iter()
                    .zip(u)
                    .map(|(&q, ui)| f64::from(q) * ui)
                    .sum();
                *c += exact - rounded * row_scale[j];
            }
        }
        let mut qb = vec![0i32; rows];
        let mut rq = Vec::new();
        for j in 0..rows {
            let s_w = row_scale[j];
            let sum_q: i64 = qw[j * cols..(j + 1) * cols]
                .iter()
                .map(|&q| i64::from(q))
                .sum();
            let zero_term = if l == 0 {
                0
            } else {
                -i64::from(HIDDEN_ZERO_POINT) * sum_q
            };
            let b_real = f64::from(b[j]) + correction[j] / codes.len().max(1) as f64;
            let bias = (b_real / s_w).round() as i64 + zero_term;
            // |Σ wx| < 2³⁰ (kernel invariant), so a bias below 2³⁰ keeps the accumulator in i32.
            if bias.abs() >= 1 << 30 {
                bail!("layer {l} row {j}: bias {bias} is too large for the i32 accumulator");
            }
            qb[j] = bias as i32;
            if l + 1 < n_layers && act_scales[l][j] == 0.0 {
                rq.push((0, 0));
            } else if l + 1 < n_layers {
                let scale = s_w / act_scales[l][j];
                if scale >= 2f64.powi(30) {
                    bail!("layer {l} row {j}: requantization scale {scale} out of range");
                }
                rq.push(quantize_multiplier(scale));
            } else {
                out_scale.push(s_w as f32);
            }
        }
        if l + 1 < n_layers {
            // This layer's outputs as the quantized model computes them, on its code grid.
            let out_scales = &act_scales[l];
            quantized_in = codes
                .iter()
                .map(|u| {
                    (0..rows)
                        .map(|j| {
                            let row = j * cols..(j + 1) * cols;
                            let acc: f64 = qw[row]
                                .iter()
                                .zip(u)
                                .map(|(&q, ui)| f64::from(q) * ui)
                                .sum();
                            let y = (row_scale[j] * acc
                                + f64::from(b[j])
                                + correction[j] / codes.len().max(1) as f64)
                                .max(0.0);
                            let s = out_scales[j];
                            if s > 0.0 {
                                (y / s).round().min(2.0 * f64::from(ACT_MAX)) * s
                            } else {
                                0.0
                            }
                        })
                        .collect()
                })
                .collect();
        }
        q_weights.push(qw);
        q_bias.push(qb);
        requant.push(rq);
    }
    let layers: Vec<LayerParams> = (0..n_layers)
        .map(|l| LayerParams {
            weights: &q_weights[l],
            bias: &q_bias[l],
            requant: &requant[l],
            scale: if l + 1 == n_layers { &out_scale } else { &[] },
        })
        .collect();
    let scales32: Vec<f32> = input_scales.iter().map(|&s| s as f32).collect();
    let mut out = vec![0u8; quantized::file_len(&actor.widths)];
    quantized::write(&actor.model, &actor.widths, &scales32, &layers, &mut out)
        .context("cannot write the int8 actor")?;
    Ok(out)
}

/// The int8 grid rule, in one place: a weight row w is quantized in steps of
/// s = max_i |w_i| / 127 (`WEIGHT_MAX`), so its codes w_i / s round into [−127, 127] and its
/// largest weight is ±127·s. Quantization-aware training applies it in f32 (`Mlp::project_int8`),
/// the quantizer and its check in f64; 0 for an all-zero row.
pub fn int8_step<F: num_traits::Float>(row: impl IntoIterator<Item = F>) -> F {
    let max = row.into_iter().fold(F::zero(), |m, v| m.max(v.abs()));
    // 127 is exact in every float type.
    max / F::from(quantized::WEIGHT_MAX).unwrap_or_else(F::one)
}

/// Whether every weight matrix of `actor` is on its per-row int8 grid, as quantization-aware
/// training leaves it (`veer-train train --qat-from`): each W_ji / s_j, with s_j = max_i |W_ji| / 127,
/// within 10⁻³ of an integer (f32 rounding of the grid points is ≈ 10⁻⁵; a trained f32 actor
/// misses by up to 0.5 on almost every row).
pub fn on_int8_grid(actor: &ActorParams) -> bool {
    (0..actor.widths.len() - 1).all(|l| {
        let (w, b) = actor.layer(l);
        let cols = w.len() / b.len().max(1);
        w.chunks(cols.max(1)).all(|row| {
            let s = int8_step(row.iter().map(|&v| f64::from(v)));
            s == 0.0
                || row.iter().all(|&v| {
                    let q = f64::from(v) / s;
                    (q - q.round()).abs() <= 1e-3
                })
        })
    })
}

/// Observations GPTQ and the bias correction use (evenly spaced through the calibration set).
const GPTQ_SAMPLES: usize = 20_000;

/// Every calibrated range is widened by this factor (inputs up to the observation bound). With
/// int16 activations it costs 0.6 bit of fifteen, and it keeps values beyond the calibration's
/// largest, which other episodes do reach, from clipping: a fresh actor calibrated on 600
/// validation episodes missed by up to 0.097 on 600 others without it, 0.032 with 1.25, 0.0062
/// with 1.5 (`tests/quantize.rs`).
const HEADROOM: f64 = 1.5;

/// GPTQ (Frantar et al. 2023, without blocking): rounds the rows × cols matrix `w` to integers
/// at the fixed per-row scales column by column, and after each column moves the rounding error
/// onto the columns not yet rounded, weighted by the inverse Hessian H⁻¹ of the layer's inputs
/// `x` (H = Σ x xᵀ + 1 % damping), so the layer's *outputs* on the calibration inputs stay as
/// close as possible instead of each weight on its own. Returns the codes, row-major.
fn gptq(w: &[f64], rows: usize, cols: usize, scale: &[f64], x: &[Vec<f64>]) -> Vec<i8> {
    let mut h = vec![0.0f64; cols * cols];
    for u in x {
        for a in 0..cols {
            for b in 0..=a {
                h[a * cols + b] += u[a] * u[b];
            }
        }
    }
    for a in 0..cols {
        for b in 0..a {
            h[b * cols + a] = h[a * cols + b];
        }
    }
    // "Act order": round the columns with the largest input energy first, while the most
    // columns are left to take their error.
    let mut order: Vec<usize> = (0..cols).collect();
    order.sort_by(|&a, &b| h[b * cols + b].total_cmp(&h[a * cols + a]));
    let hp: Vec<f64> = (0..cols * cols)
        .map(|k| h[order[k / cols] * cols + order[k % cols]])
        .collect();
    let mut wp: Vec<f64> = (0..rows * cols)
        .map(|k| w[(k / cols) * cols + order[k % cols]])
        .collect();
    let mut h = hp;
    let mean_diag = (0..cols).map(|a| h[a * cols + a]).sum::<f64>() / cols as f64;
    for a in 0..cols {
        if h[a * cols + a] == 0.0 {
            // An input that is always 0: its weights do not matter; keep them off the others.
            h[a * cols + a] = 1.0;
        }
        h[a * cols + a] += 0.01 * mean_diag.max(1e-12);
    }
    let mut q = vec![0i8; rows * cols];
    // U = upper Cholesky factor of H⁻¹ (H⁻¹ = UᵀU).
    let Some(u) = cholesky_lower(&h, cols)
        .map(|l| inverse_from_cholesky(&l, cols))
        .and_then(|hinv| cholesky_lower(&hinv, cols))
    else {
        // Not positive definite even with damping (cannot happen for a damped Gram matrix):
        // plain rounding.
        for (k, c) in q.iter_mut().enumerate() {
            *c = round_code(w[k] / scale[k / cols]);
        }
        return q;
    };
    let upper = |i: usize, k: usize| u[k * cols + i]; // Uᵢₖ = Lₖᵢ
    for i in 0..cols {
        let d = upper(i, i);
        for j in 0..rows {
            let code = round_code(wp[j * cols + i] / scale[j]);
            q[j * cols + order[i]] = code;
            let err = (wp[j * cols + i] - f64::from(code) * scale[j]) / d;
            for k in i + 1..cols {
                wp[j * cols + k] -= err * upper(i, k);
            }
        }
    }
    q
}

fn round_code(v: f64) -> i8 {
    let q_max = f64::from(quantized::WEIGHT_MAX);
    v.round().clamp(-q_max, q_max) as i8
}

/// Lower Cholesky factor L of a symmetric positive-definite n × n matrix (A = LLᵀ), or `None`.
fn cholesky_lower(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let m = nalgebra::DMatrix::from_row_slice(n, n, a);
    let l = nalgebra::linalg::Cholesky::new(m)?.unpack();
    Some(l.transpose().as_slice().to_vec())
}

/// A⁻¹ from A's lower Cholesky factor.
fn inverse_from_cholesky(l: &[f64], n: usize) -> Vec<f64> {
    let l = nalgebra::DMatrix::from_row_slice(n, n, l);
    let inv = nalgebra::linalg::Cholesky::pack_dirty(l).inverse();
    inv.transpose().as_slice().to_vec()
}

/// How far the int8 actor's actions are from the f32 actor's on a set of observations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accuracy {
    /// Observations compared.
    pub count: usize,
    /// max over observations and both outputs of |a_int8 − a_f32|.
    pub max_abs: f32,
    /// mean of |a_int8 − a_f32| over observations and both outputs.
    pub mean_abs: f64,
}

/// Compares the int8 actor `q8` (VEERQACT bytes) with the f32 actor `f32` (VEERACTR bytes).
pub fn accuracy(f32_actor: &[u8], q8: &[u8], observations: &Observations) -> Result<Accuracy> {
    let fa = veer_core::policy::actor::Actor::from_bytes(f32_actor).context("f32 actor")?;
    let qa = QuantizedActor::from_bytes(q8).context("int8 actor")?;
    let (mut max_abs, mut sum, mut count) = (0.0f32, 0.0f64, 0usize);
    for obs in observations.iter() {
        let (mut a, mut b) = ([0.0f32; 2], [0.0f32; 2]);
        fa.forward(obs, &mut a).context("f32 actor")?;
        qa.forward(obs, &mut b).context("int8 actor")?;
        for (x, y) in a.iter().zip(&b) {
            let d = (x - y).abs();
            max_abs = max_abs.max(d);
            sum += f64::from(d);
        }
        count += 1;
    }
    Ok(Accuracy {
        count,
        max_abs,
        mean_abs: sum / (2 * count.max(1)) as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantize_multiplier_represents_the_scale() {
        for &s in &[
            1e-6,
            0.000_123,
            0.25,
            0.5,
            0.999_999_999_9,
            1.0,
            3.7,
            1000.0,
        ] {
            let (m, shift) = quantize_multiplier(s);
            assert!(m >= 1 << 30, "{s}: m {m}");
            let back = f64::from(m) * 2f64.powi(shift - 31);
            assert!((back / s - 1.0).abs() < 1e-9, "{s} → {back}");
        }
        assert_eq!(quantize_multiplier(0.0), (0, 0));
        assert_eq!(quantize_multiplier(f64::NAN), (0, 0));
        assert_eq!(quantize_multiplier(1e-12), (0, 0));
    }
}

#[cfg(test)]
mod gptq_tests {
    use super::*;
    use veer_host::scenario::rng::stream;

    /// Output error ‖(W − s·Q) x‖² summed over inputs.
    fn output_error(w: &[f64], q: &[i8], s: &[f64], cols: usize, x: &[Vec<f64>]) -> f64 {
        x.iter()
            .map(|u| {
                (0..s.len())
                    .map(|j| {
                        let e: f64 = (0..cols)
                            .map(|i| (w[j * cols + i] - f64::from(q[j * cols + i]) * s[j]) * u[i])
                            .sum();
                        e * e
                    })
                    .sum::<f64>()
            })
            .sum()
    }

    #[test]
    fn gptq_beats_round_to_nearest_on_correlated_inputs() {
        let mut rng = stream(3, 0);
        let mut uniform =
            |lo: f64, hi: f64| lo + (hi - lo) * veer_host::scenario::rng::unit(&mut rng);
        let (rows, cols) = (16, 20);
        let w: Vec<f64> = (0..rows * cols).map(|_| uniform(-1.0, 1.0)).collect();
        let s: Vec<f64> = (0..rows)
            .map(|j| {
                w[j * cols..(j + 1) * cols]
                    .iter()
                    .fold(0.0f64, |m, v| m.max(v.abs()))
                    / 127.0
            })
            .collect();
        // Inputs on a 4-dimensional subspace plus a little noise: strongly correlated features.
        let basis: Vec<Vec<f64>> = (0..4)
            .map(|_| (0..cols).map(|_| uniform(-1.0, 1.0)).collect())
            .collect();
        let x: Vec<Vec<f64>> = (0..2000)
            .map(|_| {
                let c: Vec<f64> = (0..4).map(|_| uniform(-50.0, 50.0)).collect();
                (0..cols)
                    .map(|i| (0..4).map(|k| c[k] * basis[k][i]).sum::<f64>() + uniform(-0.5, 0.5))
                    .collect()
            })
            .collect();
        let rtn: Vec<i8> = (0..rows * cols)
            .map(|k| round_code(w[k] / s[k / cols]))
            .collect();
        let g = gptq(&w, rows, cols, &s, &x);
        let (e_rtn, e_g) = (
            output_error(&w, &rtn, &s, cols, &x),
            output_error(&w, &g, &s, cols, &x),
        );
        assert!(e_g < 0.5 * e_rtn, "gptq {e_g} vs rtn {e_rtn}");
    }
}

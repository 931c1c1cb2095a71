//! A multilayer perceptron Linear → ReLU → … → Linear [→ tanh], batched, with backward.
//!
//! # Parameter layout
//! An [`Mlp`] is only a shape; its parameters live in a flat `&[f32]` of [`Mlp::param_len`]
//! values (so Adam, the soft target update and checkpoints treat every network alike). Per layer
//! i (nᵢ₋₁ inputs, nᵢ outputs), in order: the weights, then the bias nᵢ, each segment starting
//! at a multiple of 16 floats (64 bytes; the padding is zero and stays zero). The weights are
//! stored *transposed*, Wᵀ (nᵢ₋₁ rows × nᵢ, so one input's fan-out is contiguous), when the layer
//! has at least [`TRANSPOSE_MIN`] outputs, and as W (nᵢ rows × nᵢ₋₁) otherwise (the 1- and 2-wide
//! heads). [`Mlp::export`] returns veer-core's file order (W row-major, then b) either way.
//!
//! # Batches
//! Activations are feature-major: a batch of B inputs of width n is an n × B row-major matrix
//! (one row per feature, the batch along the row), so bias is per row, a batch's prefix of
//! features is a prefix of memory, and the SIMD kernels run along the batch. With that layout:
//!
//! - forward: Hᵢ = relu(W Hᵢ₋₁ + b), B along the vector lanes;
//! - input gradient: δᵢ₋₁ = (Wᵀ δᵢ) ⊙ [Hᵢ₋₁ > 0], masked in the kernel's epilogue;
//! - weight gradient: ∇Wᵀ = Hᵢ₋₁ · δᵢᵀ, after transposing δᵢ to batch-major (B × nᵢ; 4 µs-class
//!   work becomes 0.5 µs-class with 8×8 AVX transposes), vectorised along nᵢ; for the narrow
//!   heads ∇W = δᵢ · Hᵢ₋₁ᵀ with Hᵢ₋₁ transposed instead. The gradient goes straight into Adam
//!   (and the soft target update) in the kernel's epilogue, or is stored ([`Mode::Store`]).

use super::adam::{AdamStep, Soft};
use super::kernels::{self, AdamOut, Gemm, Init, Isa, Out, Post};
use rand_chacha::rand_core::Rng;
use std::ops::Range;

/// Layers with at least this many outputs keep their weights transposed (see the module docs).
pub const TRANSPOSE_MIN: usize = 8;

/// Alignment of every parameter segment, in f32.
const ALIGN: usize = 16;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layer {
    /// Inputs.
    k: usize,
    /// Outputs.
    n: usize,
    /// Offset of the weights.
    w: usize,
    /// Offset of the bias.
    b: usize,
    /// Weights stored as Wᵀ (k × n) rather than W (n × k).
    t: bool,
}

impl Layer {
    /// Index of W\[out\]\[inp\] in the flat parameters.
    fn at(&self, out: usize, inp: usize) -> usize {
        if self.t {
            self.w + inp * self.n + out
        } else {
            self.w + out * self.k + inp
        }
    }

    /// (row stride, column stride) of W (n × k) as a GEMM's A operand.
    fn w_strides(&self) -> (usize, usize) {
        if self.t {
            (1, self.n)
        } else {
            (self.k, 1)
        }
    }

    /// (row stride, column stride) of Wᵀ (k × n) as a GEMM's A operand.
    fn wt_strides(&self) -> (usize, usize) {
        let (rs, cs) = self.w_strides();
        (cs, rs)
    }
}

/// The shape of an MLP: widths n₀ (input) … n_L (output), ReLU after every hidden layer,
/// optionally tanh after the last.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mlp {
    widths: Vec<usize>,
    tanh: bool,
    layers: Vec<Layer>,
    len: usize,
}

/// A batch's activations: every hidden layer's output (post-ReLU) and the network's output
/// (post-tanh for a tanh head), each feature-major (width × batch).
#[derive(Debug, Clone)]
pub struct Acts {
    batch: usize,
    /// Hidden layers' outputs.
    pub hidden: Vec<Vec<f32>>,
    /// The network's output.
    pub out: Vec<f32>,
}

impl Acts {
    /// The batch size these buffers hold.
    pub fn batch(&self) -> usize {
        self.batch
    }
}

/// Scratch of [`Mlp::backward`].
#[derive(Debug, Clone)]
pub struct BackWs {
    /// δ per layer (gradient w.r.t. the pre-activation), feature-major.
    delta: Vec<Vec<f32>>,
    /// A transposed (batch-major) δ or input.
    bm: Vec<f32>,
    /// Bias gradient.
    db: Vec<f32>,
}

/// What [`Mlp::backward`] does with the parameter gradients.
pub enum Mode<'a> {
    /// Nothing: only the input gradient is wanted.
    InputOnly,
    /// Stores them into this params-shaped vector.
    Store(&'a mut [f32]),
    /// One Adam step on the parameters, and optionally the soft target update.
    Adam(Learn<'a>),
}

/// An optimizer step's state for one network: params-shaped moments, the step's coefficients,
/// and (on target-update steps) the params-shaped target with its rate.
pub struct Learn<'a> {
    /// First moments.
    pub m: &'a mut [f32],
    /// Second moments.
    pub v: &'a mut [f32],
    /// This step's coefficients.
    pub step: AdamStep,
    /// Target parameters and τ, when targets follow this step.
    pub target: Option<(&'a mut [f32], Soft)>,
}

/// Where [`Mlp::backward`] writes the gradient w.r.t. some input rows.
pub struct InputGrad<'a> {
    /// Which input features.
    pub rows: Range<usize>,
    /// rows.len() × batch, feature-major.
    pub out: &'a mut [f32],
}

fn align(x: usize) -> usize {
    x.div_ceil(ALIGN) * ALIGN
}

/// A uniform f32 in [0, 1) from the top 24 bits of a u32.
pub fn unit_f32(rng: &mut impl Rng) -> f32 {
    (rng.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
}

impl Mlp {
    /// An MLP with these widths (at least input and output, all ≥ 1).
    pub fn new(widths: &[usize], tanh: bool) -> Mlp {
        assert!(widths.len() >= 2 && widths.iter().all(|&w| w > 0));
        let mut layers = Vec::new();
        let mut at = 0;
        for w in widths.windows(2) {
            let (k, n) = (w[0], w[1]);
            let w_off = at;
            let b_off = w_off + align(k * n);
            at = b_off + align(n);
            layers.push(Layer {
                k,
                n,
                w: w_off,
                b: b_off,
                t: n >= TRANSPOSE_MIN,
            });
        }
        Mlp {
            widths: widths.to_vec(),
            tanh,
            layers,
            len: at,
        }
    }

    /// Widths n₀ … n_L.
    pub fn widths(&self) -> &[usize] {
        &self.widths
    }

    /// Input width n₀.
    pub fn inputs(&self) -> usize {
        self.widths[0]
    }

    /// Output width n_L.
    pub fn outputs(&self) -> usize {
        self.widths[self.widths.len() - 1]
    }

    /// Whether the output goes through tanh.
    pub fn tanh(&self) -> bool {
        self.tanh
    }

    /// Length of the flat parameter vector (a multiple of 16, padding included).
    pub fn param_len(&self) -> usize {
        self.len
    }

    /// Number of real parameters Σ(nᵢ₋₁nᵢ + nᵢ), padding excluded.
    pub fn param_count(&self) -> usize {
        self.layers.iter().map(|l| l.k * l.n + l.n).sum()
    }

    /// Fresh parameters like PyTorch's `nn.Linear`: weights and biases U(−1/√fan_in,
    /// 1/√fan_in), drawn layer by layer, W in row-major (out × in) order, then b.
    pub fn init(&self, rng: &mut impl Rng) -> Vec<f32> {
        let mut p = vec![0.0; self.len];
        for l in &self.layers {
            let bound = 1.0 / (l.k as f32).sqrt();
            for o in 0..l.n {
                for i in 0..l.k {
                    p[l.at(o, i)] = (2.0 * unit_f32(rng) - 1.0) * bound;
                }
            }
            for o in 0..l.n {
                p[l.b + o] = (2.0 * unit_f32(rng) - 1.0) * bound;
            }
        }
        p
    }

    /// The parameters in veer-core's weights-file order: per layer W (row-major, out × in),
    /// then b.
    pub fn export(&self, params: &[f32]) -> Vec<f32> {
        let mut v = Vec::with_capacity(self.param_count());
        for l in &self.layers {
            for o in 0..l.n {
                for i in 0..l.k {
                    v.push(params[l.at(o, i)]);
                }
            }
            v.extend_from_slice(&params[l.b..l.b + l.n]);
        }
        v
    }

    /// `dst` ← `src` with every weight matrix on the int8 grid of `veer-train quantize`: row j
    /// (output j) rounded to multiples of s_j = max_i |W_ji| / 127, half away from zero, so
    /// q_ji = W_ji / s_j is an integer in [−127, 127] and the row's largest weight is ±127·s_j.
    /// Biases and padding are copied. A projected network projects onto the same codes.
    pub fn project_int8(&self, src: &[f32], dst: &mut [f32]) {
        dst.copy_from_slice(src);
        for l in &self.layers {
            for o in 0..l.n {
                let s = crate::quantize::int8_step((0..l.k).map(|i| src[l.at(o, i)]));
                if s > 0.0 {
                    for i in 0..l.k {
                        let at = l.at(o, i);
                        dst[at] = (src[at] / s).round() * s;
                    }
                }
            }
        }
    }

    /// Flat parameters from the weights-file order (the inverse of [`Mlp::export`]); `None`
    /// if `file` has the wrong length.
    pub fn import(&self, file: &[f32]) -> Option<Vec<f32>> {
        if file.len() != self.param_count() {
            return None;
        }
        let mut p = vec![0.0; self.len];
        let mut it = file.iter();
        for l in &self.layers {
            for o in 0..l.n {
                for i in 0..l.k {
                    p[l.at(o, i)] = *it.next()?;
                }
            }
            for o in 0..l.n {
                p[l.b + o] = *it.next()?;
            }
        }
        Some(p)
    }

    /// Activation buffers for batches of `batch`.
    pub fn acts(&self, batch: usize) -> Acts {
        let hidden = self.widths[1..self.widths.len() - 1]
            .iter()
            .map(|&w| vec![0.0; w * batch])
            .collect();
        Acts {
            batch,
            hidden,
            out: vec![0.0; self.outputs() * batch],
        }
    }

    /// Scratch for [`Mlp::backward`] at `batch`.
    pub fn back_ws(&self, batch: usize) -> BackWs {
        let widest = self.widths.iter().copied().max().unwrap_or(1);
        BackWs {
            delta: self.widths[1..]
                .iter()
                .map(|&w| vec![0.0; w * batch])
                .collect(),
            bm: vec![0.0; widest * batch],
            db: vec![0.0; widest],
        }
    }

    /// One input (`x`, n₀ values) through the network into `out` (n_L values), with the
    /// multiply-adds unfused and summed b + Σᵢ wᵢxᵢ in increasing i: the arithmetic of
    /// veer-core's `Actor::forward`, so the same bits for a tanh head (both use libm's tanhf).
    pub fn forward_one(&self, isa: Isa, params: &[f32], x: &[f32], out: &mut [f32]) {
        assert_eq!(x.len(), self.inputs());
        assert_eq!(out.len(), self.outputs());
        let widest = self.widths.iter().copied().max().unwrap_or(1);
        let mut a = x.to_vec();
        let mut y = Vec::with_capacity(widest);
        let last = self.layers.len() - 1;
        for (li, l) in self.layers.iter().enumerate() {
            y.clear();
            y.extend_from_slice(&params[l.b..l.b + l.n]);
            if l.t {
                kernels::axpy_rows(isa, &a, &params[l.w..l.w + l.k * l.n], &mut y);
            } else {
                for (o, yo) in y.iter_mut().enumerate() {
                    let row = &params[l.w + o * l.k..l.w + (o + 1) * l.k];
                    for (wi, xi) in row.iter().zip(&a) {
                        *yo += *wi * *xi;
                    }
                }
            }
            for v in y.iter_mut() {
                *v = if li == last {
                    if self.tanh {
                        libm::tanhf(*v)
                    } else {
                        *v
                    }
                } else if *v > 0.0 {
                    *v
                } else {
                    0.0
                };
            }
            std::mem::swap(&mut a, &mut y);
        }
        out.copy_from_slice(&a);
    }

    /// A batch `x` (n₀ × B feature-major, B = `acts.batch()`) through the network, keeping the
    /// activations in `acts`.
    pub fn forward(&self, isa: Isa, params: &[f32], x: &[f32], acts: &mut Acts) {
        let bsz = acts.batch;
        assert!(x.len() >= self.inputs() * bsz && params.len() >= self.len);
        let last = self.layers.len() - 1;
        for (li, l) in self.layers.iter().enumerate() {
            let (hidden, out) = (&mut acts.hidden, &mut acts.out);
            let split = li.min(hidden.len());
            let (below, here) = hidden.split_at_mut(split);
            let input: &[f32] = if li == 0 { x } else { &below[li - 1] };
            let dst: &mut [f32] = if li == last { out } else { &mut here[0] };
            let (a_rs, a_cs) = l.w_strides();
            let g = Gemm {
                m: l.n,
                n: bsz,
                k: l.k,
                a: &params[l.w..l.w + l.k * l.n],
                a_rs,
                a_cs,
                b: input,
                ldb: bsz,
                init: Init::RowBias(&params[l.b..l.b + l.n]),
                post: if li == last { Post::None } else { Post::Relu },
            };
            kernels::gemm(isa, &g, Out::Store { c: dst, ldc: bsz });
        }
        if self.tanh {
            for y in acts.out.iter_mut() {
                *y = libm::tanhf(*y);
            }
        }
    }

    /// Backpropagates `dy` (n_L × B: the loss gradient w.r.t. the output, after tanh for a
    /// tanh head) through the batch of the last [`Mlp::forward`] (`x` and `acts`).
    ///
    /// The parameter gradients go where `mode` says; with [`Mode::Adam`], `params` is updated
    /// layer by layer from the top, each layer's input gradient computed before its weights
    /// change. If `dx` is given, the gradient w.r.t. those input rows is written there.
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &self,
        isa: Isa,
        params: &mut [f32],
        x: &[f32],
        acts: &Acts,
        dy: &[f32],
        ws: &mut BackWs,
        mut mode: Mode<'_>,
        mut dx: Option<InputGrad<'_>>,
    ) {
        let bsz = acts.batch;
        let nl = self.layers.len();
        assert!(dy.len() >= self.outputs() * bsz && x.len() >= self.inputs() * bsz);
        {
            let top = &mut ws.delta[nl - 1][..self.outputs() * bsz];
            if self.tanh {
                for ((d, &g), &y) in top.iter_mut().zip(dy).zip(&acts.out) {
                    *d = g * (1.0 - y * y);
                }
            } else {
                top.copy_from_slice(&dy[..self.outputs() * bsz]);
            }
        }
        for li in (0..nl).rev() {
            let l = self.layers[li];
            let input: &[f32] = if li == 0 { x } else { &acts.hidden[li - 1] };
            let (below, here) = ws.delta.split_at_mut(li);
            let delta = &here[0][..l.n * bsz];
            let (wt_rs, wt_cs) = l.wt_strides();
            // 1. Input gradient, with the weights as they were in the forward pass.
            if li > 0 {
                let g = Gemm {
                    m: l.k,
                    n: bsz,
                    k: l.n,
                    a: &params[l.w..l.w + l.k * l.n],
                    a_rs: wt_rs,
                    a_cs: wt_cs,
                    b: delta,
                    ldb: bsz,
                    init: Init::Zero,
                    post: Post::ReluMask {
                        mask: input,
                        ld: bsz,
                    },
                };
                let c = &mut below[li - 1];
                kernels::gemm(isa, &g, Out::Store { c, ldc: bsz });
            } else if let Some(d) = dx.as_mut() {
                let r = d.rows.clone();
                assert!(r.end <= l.k && d.out.len() >= r.len() * bsz);
                let g = Gemm {
                    m: r.len(),
                    n: bsz,
                    k: l.n,
                    a: &params[l.w + r.start * wt_rs..l.w + l.k * l.n],
                    a_rs: wt_rs,
                    a_cs: wt_cs,
                    b: delta,
                    ldb: bsz,
                    init: Init::Zero,
                    post: Post::None,
                };
                kernels::gemm(isa, &g, Out::Store { c: d.out, ldc: bsz });
            }
            if matches!(mode, Mode::InputOnly) {
                continue;
            }
            // 2. Weight gradient (dense block at l.w) and bias gradient.
            let g = if l.t {
                // ∇Wᵀ (k × n) = input (k × B) · δᵀ, with δ made batch-major (B × n); the bias
                // gradient Σ_batch δ (from 0.0, in batch order) in the same pass.
                kernels::transpose_row_sums(isa, delta, l.n, bsz, &mut ws.bm, &mut ws.db);
                Gemm {
                    m: l.k,
                    n: l.n,
                    k: bsz,
                    a: input,
                    a_rs: bsz,
                    a_cs: 1,
                    b: &ws.bm,
                    ldb: l.n,
                    init: Init::Zero,
                    post: Post::None,
                }
            } else {
                // ∇W (n × k) = δ (n × B) · inputᵀ, with the input made batch-major (B × k).
                kernels::transpose(isa, &input[..l.k * bsz], l.k, bsz, &mut ws.bm);
                for (s, row) in ws.db.iter_mut().zip(delta.chunks_exact(bsz)) {
                    *s = row.iter().sum();
                }
                Gemm {
                    m: l.n,
                    n: l.k,
                    k: bsz,
                    a: delta,
                    a_rs: bsz,
                    a_cs: 1,
                    b: &ws.bm,
                    ldb: l.k,
                    init: Init::Zero,
                    post: Post::None,
                }
            };
            let (wr, br) = (l.w..l.w + l.k * l.n, l.b..l.b + l.n);
            match &mut mode {
                Mode::InputOnly => {}
                Mode::Store(grads) => {
                    let ldc = g.n;
                    kernels::gemm(
                        isa,
                        &g,
                        Out::Store {
                            c: &mut grads[wr],
                            ldc,
                        },
                    );
                    grads[br].copy_from_slice(&ws.db[..l.n]);
                }
                Mode::Adam(learn) => {
                    let target = learn.target.as_mut().map(|(t, s)| (&mut t[wr.clone()], *s));
                    let out = AdamOut {
                        p: &mut params[wr.clone()],
                        m: &mut learn.m[wr.clone()],
                        v: &mut learn.v[wr],
                        step: learn.step,
                        target,
                    };
                    kernels::gemm(isa, &g, Out::Adam(out));
                    // The bias through the same vectorised Adam epilogue, as the 1 × n product
                    // [1]·db: the sum 0 + 1·g equals g (a zero's sign aside, which Adam's
                    // arithmetic cannot tell apart here), so the bits are those of
                    // `adam::update` element by element.
                    let one = [1.0f32];
                    let gb = Gemm {
                        m: 1,
                        n: l.n,
                        k: 1,
                        a: &one,
                        a_rs: 1,
                        a_cs: 1,
                        b: &ws.db[..l.n],
                        ldb: l.n,
                        init: Init::Zero,
                        post: Post::None,
                    };
                    let target = learn.target.as_mut().map(|(t, s)| (&mut t[br.clone()], *s));
                    let out = AdamOut {
                        p: &mut params[br.clone()],
                        m: &mut learn.m[br.clone()],
                        v: &mut learn.v[br],
                        step: learn.step,
                        target,
                    };
                    kernels::gemm(isa, &gb, Out::Adam(out));
                }
            }
        }
    }
}

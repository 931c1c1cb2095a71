//! The f32 actor: y = tanh(W_L · relu(… relu(W₁ x + b₁) …) + b_L).
//!
//! Inference reads the weights straight from the file's bytes (unaligned little-endian loads),
//! with two scratch vectors of [`MAX_WIDTH`] f32 on the stack; nothing is copied or allocated.
//! Each output is b_j + Σᵢ W_ji xᵢ in eight interleaved partial sums (see `dot`).

use super::weights::{Weights, MAX_WIDTH};
use super::Policy;
use crate::error::Error;
use crate::state::Action;

/// An f32 actor over a parsed weights file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actor<'a> {
    weights: Weights<'a>,
}

#[inline]
fn f32_le(b: &[u8]) -> f32 {
    match b {
        [a, b, c, d, ..] => f32::from_le_bytes([*a, *b, *c, *d]),
        _ => 0.0,
    }
}

/// Σᵢ wᵢxᵢ for little-endian f32 weight bytes `w`: eight interleaved partial sums (lane k takes
/// i ≡ k mod 8) added pairwise at the end, so the compiler can keep them in one SIMD register.
/// The order differs from a plain left-to-right sum by rounding only (the trainer's forward is
/// matched to 1e-6, not bit for bit).
fn dot(w: &[u8], x: &[f32]) -> f32 {
    let word = |b: &[u8]| f32::from_le_bytes(b.try_into().unwrap_or([0; 4]));
    let mut lanes = [0.0f32; 8];
    let mut wc = w.chunks_exact(32);
    let mut xc = x.chunks_exact(8);
    for (wq, xq) in (&mut wc).zip(&mut xc) {
        for ((s, wi), xi) in lanes.iter_mut().zip(wq.chunks_exact(4)).zip(xq) {
            *s += word(wi) * xi;
        }
    }
    for ((s, wi), xi) in lanes
        .iter_mut()
        .zip(wc.remainder().chunks_exact(4))
        .zip(xc.remainder())
    {
        *s += word(wi) * xi;
    }
    let [a, b, c, d, e, f, g, h] = lanes;
    ((a + e) + (b + f)) + ((c + g) + (d + h))
}

impl<'a> Actor<'a> {
    /// An actor from a weights file; it must have 2 outputs (a_u, a_r).
    pub fn from_bytes(bytes: &'a [u8]) -> Result<Self, Error> {
        Self::new(Weights::parse(bytes)?)
    }

    /// An actor from parsed weights; it must have 2 outputs.
    pub fn new(weights: Weights<'a>) -> Result<Self, Error> {
        if weights.widths().last() != Some(&2) {
            return Err(Error::BadShape);
        }
        Ok(Actor { weights })
    }

    /// The weights.
    pub fn weights(&self) -> &Weights<'a> {
        &self.weights
    }

    /// The raw network output (after tanh) for `obs`, written into `out` (length = output width).
    pub fn forward(&self, obs: &[f32], out: &mut [f32]) -> Result<(), Error> {
        let widths = self.weights.widths();
        let n_in = widths.first().map_or(0, |&w| usize::from(w));
        if obs.len() != n_in {
            return Err(Error::WrongInputLen {
                expected: n_in,
                given: obs.len(),
            });
        }
        if obs.iter().any(|x| !x.is_finite()) {
            return Err(Error::NonFinite("observation"));
        }
        let mut a = [0.0f32; MAX_WIDTH];
        let mut b = [0.0f32; MAX_WIDTH];
        if let Some(dst) = a.get_mut(..n_in) {
            dst.copy_from_slice(obs);
        }
        let last = self.weights.layers() - 1;
        let mut n = n_in;
        for l in 0..=last {
            let (w, bias) = self.weights.layer(l).ok_or(Error::BadShape)?;
            let n_out = bias.len() / 4;
            let x = a.get(..n).unwrap_or(&[]);
            for ((y, row), b_j) in b
                .iter_mut()
                .zip(w.chunks_exact(4 * n))
                .zip(bias.chunks_exact(4))
            {
                let acc = f32_le(b_j) + dot(row, x);
                *y = if l == last {
                    libm::tanhf(acc)
                } else {
                    acc.max(0.0)
                };
            }
            core::mem::swap(&mut a, &mut b);
            n = n_out;
        }
        for (o, y) in out.iter_mut().zip(a.iter().take(n)) {
            *o = *y;
        }
        Ok(())
    }
}

impl Policy for Actor<'_> {
    fn input_len(&self) -> usize {
        self.weights.widths().first().map_or(0, |&w| usize::from(w))
    }

    fn act(&self, obs: &[f32]) -> Result<Action, Error> {
        let mut out = [0.0f32; 2];
        self.forward(obs, &mut out)?;
        Action::new(out[0], out[1])
    }
}

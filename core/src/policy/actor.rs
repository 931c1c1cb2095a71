//! The f32 actor: y = tanh(W_L · relu(… relu(W₁ x + b₁) …) + b_L).
//!
//! Inference reads the weights straight from the file's bytes (unaligned little-endian loads),
//! with two scratch vectors of [`MAX_WIDTH`] f32 on the stack; nothing is copied or allocated.
//! Each output is b_j + Σᵢ W_ji xᵢ in eight interleaved partial sums (see `dot`).

use super::sum::{add_tail, reduce};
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
/// i ≡ k mod 8) added pairwise at the end ([`reduce`]), so the compiler can keep them in SIMD
/// registers. The order differs from a plain left-to-right sum by rounding only (the trainer's
/// forward is matched to 1e-6, not bit for bit).
#[cfg_attr(
    all(target_arch = "x86_64", target_feature = "sse2", not(test)),
    allow(dead_code)
)]
fn dot(w: &[u8], x: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let mut wc = w.chunks_exact(32);
    let mut xc = x.chunks_exact(8);
    for (wq, xq) in (&mut wc).zip(&mut xc) {
        add_tail(&mut lanes, wq, xq);
    }
    add_tail(&mut lanes, wc.remainder(), xc.remainder());
    reduce(lanes)
}

/// out_j = Σᵢ w_ji·xᵢ for the rows of `w` (row-major, `x.len()` columns), as many as `w` and
/// `out` hold: on x86-64 the SSE2 kernel (four rows at a time, the same bits), elsewhere [`dot`]
/// per row.
fn dots(w: &[u8], x: &[f32], out: &mut [f32]) {
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
    super::sse2::dots_f32(w, x, out);
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
    for (o, row) in out.iter_mut().zip(w.chunks_exact(4 * x.len().max(1))) {
        *o = dot(row, x);
    }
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
        let (mut buf_a, mut buf_b) = ([0.0f32; MAX_WIDTH], [0.0f32; MAX_WIDTH]);
        // The layer's input and output; swapped as references, not as 1 KiB arrays.
        let (mut a, mut b) = (&mut buf_a, &mut buf_b);
        if let Some(dst) = a.get_mut(..n_in) {
            dst.copy_from_slice(obs);
        }
        let last = self.weights.layers() - 1;
        let mut n = n_in;
        for l in 0..=last {
            let (w, bias) = self.weights.layer(l).ok_or(Error::BadShape)?;
            let n_out = bias.len() / 4;
            let x = a.get(..n).unwrap_or(&[]);
            let y = b.get_mut(..n_out).ok_or(Error::BadShape)?;
            dots(w, x, y);
            for (y, b_j) in y.iter_mut().zip(bias.chunks_exact(4)) {
                let acc = f32_le(b_j) + *y;
                *y = if l == last {
                    libm::tanhf(acc)
                } else {
                    acc.max(0.0)
                };
            }
            core::mem::swap(&mut a, &mut b);
            n = n_out;
        }
        // Finite weights can still overflow (1e38 · 1e38 = inf, inf − inf = NaN): an output that
        // is not finite is an error, never an action (found by fuzzing the weights file).
        let y = a.get(..n).unwrap_or(&[]);
        if y.iter().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("actor output"));
        }
        for (o, y) in out.iter_mut().zip(y) {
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

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::policy::kernel::tests::Lcg;
    use std::vec::Vec;

    #[test]
    fn an_overflowing_actor_is_an_error_not_a_nan_action() {
        // Finite weights of ±3e38: the hidden sums overflow to +inf, the output's to inf − inf.
        let widths = [2u16, 2, 2];
        let params = [
            3e38f32, 3e38, 3e38, 3e38, 0.0, 0.0, 3e38, -3e38, 3e38, -3e38, 0.0, 0.0,
        ];
        let mut file = [0u8; 128];
        let len = crate::policy::weights::file_len(&widths);
        crate::policy::weights::write("point-mass", &widths, &params, &mut file[..len]).unwrap();
        let actor = Actor::from_bytes(&file[..len]).unwrap();
        let mut y = [0.0f32; 2];
        assert_eq!(
            actor.forward(&[1.0, 1.0], &mut y),
            Err(Error::NonFinite("actor output"))
        );
        assert!(actor.act(&[1.0, 1.0]).is_err());
        assert!(actor.forward(&[0.0, 0.0], &mut y).is_ok());
    }

    #[test]
    fn dots_keep_the_bits_of_the_scalar_dot_product() {
        // On x86-64 `dots` is the SSE2 kernel; it must give the scalar loop's bits for every
        // width (all residues mod 8), row count (blocks of 4 and the rest) and for signed zeros,
        // subnormals and magnitudes whose sums round.
        let mut rng = Lcg(11);
        let special = [
            0.0,
            -0.0,
            1e-40,
            -1e-40,
            3.0e38,
            -3.0e38,
            1.0 + f32::EPSILON,
        ];
        for case in 0..400 {
            let n = 1 + (rng.next_u32() % 140) as usize;
            let rows = 1 + (rng.next_u32() % 13) as usize;
            let draw = |rng: &mut Lcg| match rng.next_u32() % 8 {
                0 => special[(rng.next_u32() % 7) as usize],
                _ => rng.unit() * 10f32.powi((rng.next_u32() % 7) as i32 - 3),
            };
            let x: Vec<f32> = (0..n).map(|_| draw(&mut rng)).collect();
            let w: Vec<u8> = (0..rows * n)
                .flat_map(|_| draw(&mut rng).to_le_bytes())
                .collect();
            let mut got = std::vec![f32::NAN; rows];
            dots(&w, &x, &mut got);
            for (j, g) in got.iter().enumerate() {
                let want = dot(&w[4 * n * j..4 * n * (j + 1)], &x);
                assert_eq!(g.to_bits(), want.to_bits(), "case {case} n {n} row {j}");
            }
        }
    }
}

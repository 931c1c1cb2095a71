//! Deterministic random actors (feature `actors`): the bytes of `VEERACTR` and `VEERQACT` files
//! of any shape, from a seed, through veer-core's own writers. Not trained: for exercising
//! parsers, inference and the closed loop without a shipped file.

extern crate alloc;

use crate::Lcg;
use alloc::vec;
use alloc::vec::Vec;
use veer_core::policy::quantized::{self, LayerParams};
use veer_core::policy::weights;

/// A VEERACTR file: weights U(±1/√fan_in), the TD3 initialisation.
pub fn f32_actor(widths: &[u16], seed: u64) -> Vec<u8> {
    let mut rng = Lcg(seed);
    let mut params = Vec::new();
    for w in widths.windows(2) {
        let bound = 1.0 / f32::from(w[0]).sqrt();
        let n = usize::from(w[0]) * usize::from(w[1]) + usize::from(w[1]);
        params.extend((0..n).map(|_| bound * rng.unit()));
    }
    let mut out = vec![0; weights::file_len(widths)];
    let len = weights::write("point-mass", widths, &params, &mut out).expect("valid actor");
    out.truncate(len);
    out
}

/// A VEERQACT file with random int8 weights and valid requantization.
pub fn int8_actor(widths: &[u16], seed: u64) -> Vec<u8> {
    let mut rng = Lcg(seed);
    let n = widths.len() - 1;
    let input_scales: Vec<f32> = (0..widths[0])
        .map(|_| 0.01 + 0.05 * rng.unit().abs())
        .collect();
    let mut w8 = Vec::new();
    let mut bias = Vec::new();
    let mut requant = Vec::new();
    let mut scale = Vec::new();
    for (l, w) in widths.windows(2).enumerate() {
        let (cols, rows) = (usize::from(w[0]), usize::from(w[1]));
        w8.push(
            (0..rows * cols)
                .map(|_| ((rng.next_u32() % 255) as i32 - 127) as i8)
                .collect::<Vec<i8>>(),
        );
        bias.push(
            (0..rows)
                .map(|_| (rng.next_u32() % 2001) as i32 - 1000)
                .collect::<Vec<i32>>(),
        );
        if l + 1 < n {
            requant.push(
                (0..rows)
                    .map(|_| ((1 << 30) + (rng.next_u32() % (1 << 30)) as i32, -10))
                    .collect::<Vec<(i32, i32)>>(),
            );
        } else {
            requant.push(Vec::new());
            scale = (0..rows).map(|_| 1e-4 * (1.0 + rng.unit().abs())).collect();
        }
    }
    let params: Vec<LayerParams> = (0..n)
        .map(|l| LayerParams {
            weights: &w8[l],
            bias: &bias[l],
            requant: &requant[l],
            scale: if l + 1 == n { &scale } else { &[] },
        })
        .collect();
    let mut out = vec![0; quantized::file_len(widths)];
    let len = quantized::write("point-mass", widths, &input_scales, &params, &mut out)
        .expect("valid int8 actor");
    out.truncate(len);
    out
}

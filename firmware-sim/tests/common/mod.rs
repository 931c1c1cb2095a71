//! Test actors: deterministic random networks in both file formats (no trained file needed).
#![allow(dead_code)]

use veer_core::policy::quantized::{self, LayerParams};
use veer_core::policy::weights;

/// The point mass's actor shape (observation 20 → 2 × 64 → 2).
pub const WIDTHS: [u16; 4] = [20, 64, 64, 2];

struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) as u32
    }
    /// Uniform in [−1, 1).
    fn unit(&mut self) -> f32 {
        self.next() as f32 / (1u64 << 31) as f32 * 2.0 - 1.0
    }
}

/// A VEERACTR file: weights U(±1/√fan_in), the TD3 initialisation.
pub fn f32_actor(seed: u64) -> Vec<u8> {
    let mut rng = Lcg(seed);
    let mut params = Vec::new();
    for w in WIDTHS.windows(2) {
        let bound = 1.0 / f32::from(w[0]).sqrt();
        let n = usize::from(w[0]) * usize::from(w[1]) + usize::from(w[1]);
        params.extend((0..n).map(|_| bound * rng.unit()));
    }
    let mut out = vec![0; weights::file_len(&WIDTHS)];
    let len = weights::write("point-mass", &WIDTHS, &params, &mut out).expect("valid actor");
    out.truncate(len);
    out
}

/// A VEERQACT file with random int8 weights and valid requantization.
pub fn int8_actor(seed: u64) -> Vec<u8> {
    let mut rng = Lcg(seed);
    let n = WIDTHS.len() - 1;
    let input_scales: Vec<f32> = (0..WIDTHS[0])
        .map(|_| 0.01 + 0.05 * rng.unit().abs())
        .collect();
    let mut w8 = Vec::new();
    let mut bias = Vec::new();
    let mut requant = Vec::new();
    let mut scale = Vec::new();
    for (l, w) in WIDTHS.windows(2).enumerate() {
        let (cols, rows) = (usize::from(w[0]), usize::from(w[1]));
        w8.push(
            (0..rows * cols)
                .map(|_| ((rng.next() % 255) as i32 - 127) as i8)
                .collect::<Vec<i8>>(),
        );
        bias.push(
            (0..rows)
                .map(|_| (rng.next() % 2001) as i32 - 1000)
                .collect::<Vec<i32>>(),
        );
        if l + 1 < n {
            requant.push(
                (0..rows)
                    .map(|_| ((1 << 30) + (rng.next() % (1 << 30)) as i32, -10))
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
    let mut out = vec![0; quantized::file_len(&WIDTHS)];
    let len = quantized::write("point-mass", &WIDTHS, &input_scales, &params, &mut out)
        .expect("valid int8 actor");
    out.truncate(len);
    out
}

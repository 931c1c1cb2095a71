//! The f32 dot product's summation order, shared by the portable actor and the SSE2 kernel so
//! that both give the same bits: eight partial sums (lane k takes every eighth product), added
//! pairwise at the end.
//!
//! A leaf: it imports nothing, so [`actor`](super::actor) and the private `sse2` kernel both
//! import it downward.

/// lanes[k] += w_k·x_k for the k that `lanes`, `w` (f32 bytes) and `x` all hold.
#[inline(always)]
pub(super) fn add_tail(lanes: &mut [f32], w: &[u8], x: &[f32]) {
    for ((s, wi), xi) in lanes.iter_mut().zip(w.chunks_exact(4)).zip(x) {
        *s += f32::from_le_bytes(wi.try_into().unwrap_or([0; 4])) * xi;
    }
}

/// The eight partial sums of a dot product, added pairwise: ((s₀ + s₄) + (s₁ + s₅)) + ((s₂ + s₆)
/// + (s₃ + s₇)).
#[inline(always)]
pub(super) fn reduce(lanes: [f32; 8]) -> f32 {
    let [a, b, c, d, e, f, g, h] = lanes;
    ((a + e) + (b + f)) + ((c + g) + (d + h))
}

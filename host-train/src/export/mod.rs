//! Actor export: veer's weights file (`VEERACTR`, read by veer-core without allocation) and ONNX.
//!
//! [`ActorParams`] is the exchange type between the trainer, the files and the interchange
//! formats: layer widths n₀ … n_L and the parameters in file order (per layer W row-major
//! nᵢ × nᵢ₋₁, then b), ReLU between layers and tanh at the end.

// tract-onnx and prost (≈ 115 crates) only when ONNX is asked for: feature `onnx`, on by default.
#[cfg(feature = "onnx")]
pub mod onnx;

use anyhow::{bail, Context, Result};
use veer_core::policy::weights::{self, Weights};

/// An MLP actor's shape and parameters in veer's file order.
#[derive(Debug, Clone, PartialEq)]
pub struct ActorParams {
    /// Model name written into the weights file (`point-mass`, `robot`, `kvlcc2`).
    pub model: String,
    /// Layer widths n₀ (observation) … n_L (= 2, the action).
    pub widths: Vec<u16>,
    /// Per layer: W (row-major, nᵢ rows × nᵢ₋₁ columns), then b.
    pub params: Vec<f32>,
}

impl ActorParams {
    /// Checks the shape: at least one layer, two outputs, parameter count matching the widths.
    pub fn validate(&self) -> Result<()> {
        if self.widths.len() < 2 {
            bail!("an actor needs at least one layer");
        }
        if self.widths.last() != Some(&2) {
            bail!(
                "an actor has 2 outputs, this one has {:?}",
                self.widths.last()
            );
        }
        let want = weights::param_count(&self.widths);
        if self.params.len() != want {
            bail!(
                "widths {:?} need {want} parameters, {} given",
                self.widths,
                self.params.len()
            );
        }
        if let Some(i) = self.params.iter().position(|p| !p.is_finite()) {
            bail!("parameter {i} is not finite");
        }
        Ok(())
    }

    /// The `VEERACTR` weights file.
    pub fn to_weights_file(&self) -> Result<Vec<u8>> {
        self.validate()?;
        let mut out = vec![0u8; weights::file_len(&self.widths)];
        weights::write(&self.model, &self.widths, &self.params, &mut out)
            .context("cannot write weights")?;
        Ok(out)
    }

    /// Reads a `VEERACTR` weights file (checked by veer-core's parser).
    pub fn from_weights_file(bytes: &[u8]) -> Result<Self> {
        let w = Weights::parse(bytes)?;
        let mut params = Vec::with_capacity(weights::param_count(w.widths()));
        for l in 0..w.layers() {
            let (ws, bs) = w.layer(l).context("layer out of range")?;
            for chunk in ws.chunks_exact(4).chain(bs.chunks_exact(4)) {
                params.push(f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]));
            }
        }
        Ok(ActorParams {
            model: w.model().to_string(),
            widths: w.widths().to_vec(),
            params,
        })
    }

    /// (W, b) of layer `l` as slices of `params`.
    pub fn layer(&self, l: usize) -> (&[f32], &[f32]) {
        let mut at = 0;
        for (i, w) in self.widths.windows(2).enumerate() {
            let (n_in, n_out) = (usize::from(w[0]), usize::from(w[1]));
            if i == l {
                return (
                    &self.params[at..at + n_in * n_out],
                    &self.params[at + n_in * n_out..at + n_in * n_out + n_out],
                );
            }
            at += n_in * n_out + n_out;
        }
        (&[], &[])
    }
}

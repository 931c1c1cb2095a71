//! Actor export: veer's weights file (`VEERACTR`, read by veer-core without allocation) and ONNX;
//! and actor files in: [`read_actor`] (an f32 actor's parameters, by extension), [`actor_file`]
//! (any actor file to run: veer-sim's one actor reader, ONNX on top).
//!
//! [`ActorParams`] is the exchange type between the trainer, the files and the interchange
//! formats: layer widths n₀ … n_L and the parameters in file order (per layer W row-major
//! nᵢ × nᵢ₋₁, then b), ReLU between layers and tanh at the end.

// tract-onnx and prost (≈ 115 crates) only when ONNX is asked for: feature `onnx`, on by default.
#[cfg(feature = "onnx")]
pub mod onnx;

use anyhow::{bail, Context, Result};
use std::path::Path;
use veer_core::policy::weights::{self, Weights};
use veer_host::input::{self, Limit};
use veer_host::model::ModelKind;
use veer_sim::run::{ActorFile, Origin};

/// Why an `.onnx` path is refused: ONNX is a build feature (on by default).
#[cfg(not(feature = "onnx"))]
pub const NO_ONNX: &str =
    "this veer-train was built without ONNX (the `onnx` feature, on by default)";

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
        Ok(weights::check_finite(self.params.iter().copied())?)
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

/// Reads an actor file by extension: `.onnx` through the ONNX importer, else a veer weights file.
pub fn read_actor(path: &Path, model: Option<ModelKind>) -> Result<ActorParams> {
    let bytes =
        input::read(path, Limit::ACTOR).with_context(|| format!("reading {}", path.display()))?;
    parse_actor(path, &bytes, model)
}

/// [`read_actor`] on bytes already read from `path` (the extension chooses the format).
fn parse_actor(path: &Path, bytes: &[u8], model: Option<ModelKind>) -> Result<ActorParams> {
    if path.extension().is_some_and(|e| e == "onnx") {
        #[cfg(not(feature = "onnx"))]
        bail!("{}: {NO_ONNX} (model {model:?})", path.display());
        #[cfg(feature = "onnx")]
        onnx::import(bytes, model.map_or("", |m| m.name()))
            .with_context(|| format!("{}", path.display()))
    } else {
        ActorParams::from_weights_file(bytes).with_context(|| format!("{}", path.display()))
    }
}

/// The actor at `path` for `model`'s scenarios, for every command that runs one: veer-sim's
/// [`ActorFile`] (the one reader of VEERACTR and VEERQACT files, by their magic bytes), with an
/// ONNX model (`.onnx`, feature `onnx`) made a VEERACTR file first. Whether it fits the
/// scenarios is [`veer_sim::run::check_pair`]'s (every run checks it).
pub fn actor_file(path: &Path, model: ModelKind) -> Result<ActorFile> {
    let raw =
        input::read(path, Limit::ACTOR).with_context(|| format!("reading {}", path.display()))?;
    let bytes = if ActorFile::has_magic(&raw) {
        raw
    } else {
        parse_actor(path, &raw, Some(model))?.to_weights_file()?
    };
    Ok(ActorFile::from_bytes(
        Origin::File(path.to_path_buf()),
        bytes,
    )?)
}

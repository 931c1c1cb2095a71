//! `checkpoint.bin`: TD3's state, the loop's state and the configuration they were trained
//! under, in one file that a resume continues from bit-identically.
//!
//! Version 2 (`VEERRUN2`): the magic, the length of the JSON [`Saved`] record, the JSON, TD3's
//! checkpoint ([`Td3::save`]), and a CRC-32 of everything before it, so that an edited step count
//! or seed is caught, not trusted. Version 1 (`VEERRUN1`: no configuration, no CRC over the loop
//! state) is still resumed, with the checks it allows.

use crate::config::TrainConfig;
use crate::run_dir::{nan_as_null, MetricsRow, RunDir};
use crate::td3::Td3;
use anyhow::{ensure, Context, Result};
use serde::{Deserialize, Serialize};
use veer_host::scenario::curriculum::Curriculum;
use veer_host::scenario::format::Identity;

const MAGIC: &[u8; 8] = b"VEERRUN2";
const MAGIC_V1: &[u8; 8] = b"VEERRUN1";

/// The training loop's state besides TD3's.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub(super) struct LoopState {
    /// Environment steps done.
    pub step: u64,
    /// Episodes finished.
    pub episodes: u64,
    /// Every validation so far (`metrics.csv`).
    pub metrics: Vec<MetricsRow>,
    /// Loss sums (critic, actor) since the last validation.
    #[serde(with = "nan_as_null")]
    pub loss_sum: [f64; 2],
    /// The number of losses in each sum.
    pub loss_count: (u64, u64),
    /// The adaptive curriculum's failure rates (runs with `curriculum` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curriculum: Option<Curriculum>,
}

/// The scenarios a run trains and validates on, by content: a resume refuses other files under
/// the same paths (a replaced pool would continue the run silently on other scenarios).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub(super) struct Inputs {
    /// The pool's records the sampler draws from (`None` in the baseline box).
    pub pool: Option<Identity>,
    /// The validation set.
    pub validation: Identity,
}

/// The JSON record of a version 2 checkpoint (its field names are the file format).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Saved {
    config: TrainConfig,
    progress: LoopState,
    /// Absent in checkpoints written before it was recorded (then not checked on resume).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    inputs: Option<Inputs>,
}

/// A checkpoint read back.
pub(super) struct Checkpoint {
    pub td3: Td3,
    pub state: LoopState,
    /// The configuration it was trained under (version 2 only).
    pub config: Option<TrainConfig>,
    /// The scenarios it was trained and validated on, if the checkpoint records them.
    pub inputs: Option<Inputs>,
}

/// Writes the checkpoint of `dir`, atomically.
pub(super) fn save(
    dir: &RunDir,
    cfg: &TrainConfig,
    inputs: &Inputs,
    td3: &Td3,
    state: &LoopState,
) -> Result<()> {
    let mut bytes = MAGIC.to_vec();
    let saved = Saved {
        config: cfg.clone(),
        progress: state.clone(),
        inputs: Some(*inputs),
    };
    let json = serde_json::to_vec(&saved)?;
    bytes.extend_from_slice(&(json.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&json);
    td3.save(&mut bytes)?;
    let crc = crc32fast::hash(&bytes);
    bytes.extend_from_slice(&crc.to_le_bytes());
    dir.write(RunDir::CHECKPOINT, &bytes)
}

/// Reads the checkpoint of `dir`.
pub(super) fn load(dir: &RunDir) -> Result<Checkpoint> {
    let bytes = dir.read(RunDir::CHECKPOINT)?;
    let path = dir.file(RunDir::CHECKPOINT);
    let name = path.display();
    let v1 = bytes.get(..8) == Some(&MAGIC_V1[..]);
    ensure!(
        v1 || bytes.get(..8) == Some(&MAGIC[..]),
        "{name} is not a veer run checkpoint (magic {:?}, expected {:?})",
        String::from_utf8_lossy(bytes.get(..8).unwrap_or(&bytes)),
        String::from_utf8_lossy(MAGIC)
    );
    let body = if v1 {
        &bytes[..]
    } else {
        ensure!(
            bytes.len() >= 20,
            "{name}: truncated ({} bytes)",
            bytes.len()
        );
        let (body, crc) = bytes.split_at(bytes.len() - 4);
        let stored = u32::from_le_bytes(crc.try_into()?);
        ensure!(
            stored == crc32fast::hash(body),
            "{name}: checksum mismatch: the file is damaged or was edited (a checkpoint is only ever written whole by veer-train)"
        );
        body
    };
    let len = u64::from_le_bytes(
        body.get(8..16)
            .with_context(|| format!("{name}: truncated"))?
            .try_into()?,
    );
    let end = usize::try_from(len)
        .ok()
        .and_then(|l| l.checked_add(16))
        .filter(|&e| e <= body.len())
        .with_context(|| format!("{name}: truncated (loop state of {len} bytes)"))?;
    let json = &body[16..end];
    let (state, config, inputs) = if v1 {
        let state: LoopState =
            serde_json::from_slice(json).with_context(|| format!("{name}: bad loop state"))?;
        (state, None, None)
    } else {
        let saved: Saved =
            serde_json::from_slice(json).with_context(|| format!("{name}: bad loop state"))?;
        (saved.progress, Some(saved.config), saved.inputs)
    };
    let td3 =
        Td3::from_checkpoint(&body[end..]).with_context(|| format!("{name}: bad TD3 state"))?;
    Ok(Checkpoint {
        td3,
        state,
        config,
        inputs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loop_state_floats_read_back_to_the_same_bits() {
        // Found by the Slurm smoke (ci/slurm/smoke): without serde_json's float_roundtrip,
        // 0.36881559220389803 read back one ulp off and a resumed run's checkpoint differed.
        let hard = [
            0.368_815_592_203_898_03,
            0.913_705_583_756_345_1,
            0.123_393_316_195_372_76,
        ];
        let mut rng = veer_testkit::Lcg(7);
        let mut values: Vec<f64> = hard.to_vec();
        values.extend((0..2000).map(|_| (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64));
        let p = LoopState {
            metrics: values
                .iter()
                .map(|&v| MetricsRow {
                    step: 1,
                    episodes: 1,
                    success: v,
                    success_n: [v; 3],
                    success_cr: [v; 5],
                    critic_loss: v,
                    actor_loss: v,
                })
                .collect(),
            ..LoopState::default()
        };
        let back: LoopState = serde_json::from_slice(&serde_json::to_vec(&p).unwrap()).unwrap();
        for (a, b) in p.metrics.iter().zip(&back.metrics) {
            assert_eq!(a.success.to_bits(), b.success.to_bits(), "{}", a.success);
        }
    }

    #[test]
    fn loop_state_with_an_empty_cr_bin_survives_the_checkpoint() {
        let row = MetricsRow {
            step: 20_000,
            episodes: 7,
            success: 0.5,
            success_n: [0.25, 0.5, 0.75],
            success_cr: [f64::NAN, 0.1, 0.2, 0.3, 0.4],
            critic_loss: 0.01,
            actor_loss: -0.2,
        };
        let p = LoopState {
            metrics: vec![row.clone()],
            ..LoopState::default()
        };
        let back: LoopState = serde_json::from_slice(&serde_json::to_vec(&p).unwrap()).unwrap();
        let got = &back.metrics[0];
        assert!(got.success_cr[0].is_nan());
        assert_eq!(got.success_cr[1..], row.success_cr[1..]);
        assert_eq!(got.success_n, row.success_n);
        assert_eq!((got.step, got.episodes), (row.step, row.episodes));
    }
}

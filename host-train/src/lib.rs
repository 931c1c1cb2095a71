//! # veer-train
//!
//! The host side of veer: scenario pools, CR-targeted sampling, validation sets, the baseline box
//! environment, TD3 training, evaluation, plots and actor export. Every physical computation is
//! veer-core's; the binary `veer-train` is a thin CLI over this library.
//!
//! - [`scenario`]: generator, pool files, sampler, validation sets, JSON Lines.
//! - [`baseline`]: the random baseline box's seeded sampler and CR statistics.
//! - [`td3`]: the TD3 learner (Fujimoto et al. 2018) with the paper's hyperparameters, its MLPs
//!   on AVX2+FMA kernels, Adam, the replay buffer and bit-exact checkpoints.
//! - [`train`]: the training loop (validation, metrics, checkpoints, resume).
//! - [`eval`]: success and minimum-distance statistics of a policy on a scenario set.
//! - [`export`]: the weights file and ONNX.
//! - [`quantize`]: post-training int8 quantization (veer-core's `VEERQACT`).
//! - [`bench`](mod@bench): the throughput of the full training loop.

pub mod baseline;
pub mod bench;
pub mod eval;
pub mod export;
pub mod model;
pub mod plot;
pub mod quantize;
pub mod scenario;
pub mod td3;
pub mod train;

//! # veer-train
//!
//! The trainer: the baseline box environment, TD3 training, evaluation runs, actor export and
//! int8 quantization. Every physical computation is veer-core's; models, scenario files and plots
//! are veer-host's (shared with veer-sim); the binary `veer-train` parses with [`cli`] and
//! maps the result to an exit status.
//!
//! - [`cli`]: the `veer-train` command line, one module per command group.
//! - [`baseline`]: the random baseline box's seeded sampler and CR statistics.
//! - [`td3`]: the TD3 learner (Fujimoto et al. 2018) with the paper's hyperparameters, its MLPs
//!   on AVX2+FMA kernels, Adam, the replay buffer and bit-exact checkpoints.
//! - [`config`]: [`config::TrainConfig`], everything a run depends on, and train's defaults.
//! - [`run_dir`]: a run's directory, the one owner of its files (`metrics.csv` by column name).
//! - [`train`]: the training loop (environment, validation, checkpoints, resume), with veer's
//!   options beyond the paper, each off by default: quantization-aware training, learning-rate
//!   annealing, the adaptive CR curriculum (docs/training.md).
//! - [`export`]: the weights file and ONNX.
//! - [`stats`]: the statistics of the study report and the sampler's fit: mean and variance,
//!   Student's and Welch's 95 % intervals, t quantiles, Pearson's chi-square test (statrs'
//!   distributions).
//! - [`gof`]: the sampler's goodness of fit to its target (Pearson's test of its draws).
//! - [`quantize`]: post-training int8 quantization (veer-core's `VEERQACT`).
//! - [`bench`](mod@bench): the throughput of the full training loop.
//! - [`study`]: a grid of runs as one file, run locally or as a Slurm job array, and its report.

// `unsafe` only in `td3::kernels` (the AVX2+FMA kernels behind run-time detection in
// td3/kernels/avx2.rs, called from td3/kernels.rs's dispatch, and MXCSR for flushing subnormals
// in td3/kernels/mxcsr.rs) and `td3::pair` (handing a borrowed closure to the update's second
// thread); one SAFETY comment per block.
#![deny(unsafe_code)]

pub mod baseline;
pub mod bench;
pub mod cli;
pub mod config;
pub mod export;
pub mod gof;
pub mod quantize;
pub mod run_dir;
pub mod stats;
pub mod study;
pub mod td3;
pub mod train;

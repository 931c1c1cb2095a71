//! Scenarios: the generator, pool files, the CR-targeted sampler and an adaptive
//! curriculum over it, validation sets, JSONL, the
//! authors' plain-text layout, and [`set`]: the one loader of a scenario file for evaluation.

pub mod authors;
pub mod curriculum;
pub mod format;
pub mod generator;
pub mod jsonl;
pub mod pool;
pub mod rng;
pub mod sampler;
pub mod set;
pub mod source;
pub mod stats;
pub mod validation;

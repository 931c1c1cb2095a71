//! Scenarios: the generator, pool files, the CR-targeted sampler, validation sets, JSONL and the
//! authors' plain-text layout.

pub mod authors;
pub mod format;
pub mod generator;
pub mod jsonl;
pub mod pool;
pub mod rng;
pub mod sampler;
pub mod source;
pub mod stats;
pub mod validation;

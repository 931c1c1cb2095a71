//! JSON Lines scenario import (the CR of each scenario is recomputed, so small inputs only).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use veer_core::preset::RiskProfile;
use veer_core::risk::Grid;
use veer_host::scenario::jsonl;

fuzz_target!(|data: &[u8]| {
    let grid = Grid::new(3, 3).expect("a 3 x 3 grid");
    if let Ok(imp) = jsonl::import_bytes(
        data,
        Path::new("fuzz.jsonl"),
        grid,
        None,
        RiskProfile::Authors,
    ) {
        for r in &imp.records {
            assert!(r.scenario().is_ok() && u32::from(r.hits) <= grid.cells());
        }
    }
});

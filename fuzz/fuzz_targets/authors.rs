//! The authors' plain-text layout (`scenario::authors::parse`): the input is the seven files'
//! texts (U0, R0, OBST_X0, OBST_Y0, OBST_VX0, OBST_VY0, CR) separated by NUL bytes. The CR of
//! each scenario is recomputed, on a 3 x 3 grid to keep the runs fast.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use veer_core::preset::RiskProfile;
use veer_core::risk::Grid;
use veer_host::model::ModelKind;
use veer_host::scenario::authors::{parse, FILES};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut parts = text.split('\0');
    let texts: [&str; FILES.len()] = std::array::from_fn(|_| parts.next().unwrap_or(""));
    let grid = Grid::new(3, 3).expect("a 3 x 3 grid");
    let model = ModelKind::PointMass;
    if let Ok(imp) = parse(Path::new("fuzz"), &texts, model, grid, RiskProfile::Authors) {
        // One scenario a non-blank line of U0 (after a leading byte-order mark), each valid,
        // its CR within the grid.
        let u0 = texts[0].strip_prefix('\u{feff}').unwrap_or(texts[0]);
        let lines = u0.lines().filter(|l| !l.trim().is_empty()).count();
        assert_eq!(imp.records.len(), lines);
        assert_eq!(imp.agreement.scenarios, lines);
        for r in &imp.records {
            assert!(r.scenario().is_ok() && u32::from(r.hits) <= grid.cells());
        }
    }
});

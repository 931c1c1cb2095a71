//! Scenario files for reader tests (feature `scenarios`), written with veer-host's writers.

extern crate std;

use std::path::Path;
use std::vec::Vec;
use veer_core::dynamics::PointMass;
use veer_core::preset::Preset;
use veer_core::risk::Grid;
use veer_host::model::ModelKind;
use veer_host::scenario::format::{header_with_preset, FileKind};
use veer_host::scenario::generator::Generator;
use veer_host::scenario::pool::write_scenario_file;

/// Writes a 10-record point-mass validation set to `path` whose header records the point-mass
/// preset changed by `edit` (a file made under other preset values: stale CR).
pub fn stale_validation_set(path: &Path, edit: impl Fn(&mut Preset)) {
    let mut preset = ModelKind::PointMass.preset();
    edit(&mut preset);
    let g = Generator::new(PointMass::default(), Grid::default(), 5);
    let records: Vec<_> = (0..10).map(|i| g.record(i)).collect();
    let h = header_with_preset(
        FileKind::Validation,
        ModelKind::PointMass,
        &preset,
        Grid::default(),
        5,
        10,
    );
    write_scenario_file(path, &h, &records).expect("a writable temporary path");
}

//! Stale data: a scenario file whose header records other preset values than the model's preset
//! in force (CR computed under other rules) is refused by name, unless explicitly accepted.

use std::path::Path;
use veer_core::preset::{Preset, RiskProfile};
use veer_core::risk::Grid;
use veer_host::model::ModelKind;
use veer_host::scenario::format::{header_with_preset, FileKind, FormatError, ReadRules};
use veer_host::scenario::generator::Generator;
use veer_host::scenario::pool::{write_scenario_file, ScenarioFile};
use veer_host::scenario::set::{Expect, ScenarioSet};

/// A file name, the header field an edit changes, the edit.
type Edit = (&'static str, &'static str, fn(&mut Preset));

/// A 20-record validation set of the point mass whose header says `edit` of the preset.
fn file(path: &Path, edit: impl Fn(&mut Preset)) {
    let model = ModelKind::PointMass;
    let mut preset = model.preset();
    edit(&mut preset);
    let g = Generator::new(
        veer_core::dynamics::PointMass::default(),
        Grid::default(),
        3,
    );
    let records: Vec<_> = (0..20).map(|i| g.record(i)).collect();
    let h = header_with_preset(FileKind::Validation, model, &preset, Grid::default(), 3, 20);
    write_scenario_file(path, &h, &records).unwrap();
}

#[test]
fn a_header_that_differs_from_the_preset_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let authors = RiskProfile::Authors;

    // The preset in force: opens.
    let same = dir.path().join("same.val");
    file(&same, |_| {});
    ScenarioFile::open_expecting(&same, None, None, authors).unwrap();
    ScenarioSet::open(
        &same,
        Expect::validation(ModelKind::PointMass),
        authors.into(),
    )
    .unwrap();

    let edits: [Edit; 4] = [
        ("r.val", "r_coll", |p| p.r_coll = 2.5),
        ("dt.val", "dt", |p| p.dt = 0.05),
        ("tlim.val", "t_lim", |p| p.t_lim = 12.0),
        ("speed.val", "obstacle speed range", |p| {
            p.obstacle_speed.hi = 3.0
        }),
    ];
    for (name, field, edit) in edits {
        let path = dir.path().join(name);
        file(&path, edit);
        let e = ScenarioFile::open_expecting(&path, None, None, authors).unwrap_err();
        assert!(
            matches!(e.unnamed(), FormatError::PresetMismatch { diff, .. } if diff.field == field),
            "{name}: {e}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains(field) && msg.contains("--accept-file-preset"),
            "{msg}"
        );
        // Training's reader is strict too.
        assert!(ScenarioSet::open(
            &path,
            Expect::validation(ModelKind::PointMass),
            authors.into()
        )
        .is_err());
        // Accepted explicitly: opens, the profile still checked.
        let accept = ReadRules {
            profile: authors,
            accept_file_preset: true,
        };
        ScenarioFile::open_expecting(&path, None, None, accept).unwrap();
        let other = ReadRules {
            profile: RiskProfile::PaperText,
            accept_file_preset: true,
        };
        let e = ScenarioFile::open_expecting(&path, None, None, other).unwrap_err();
        assert!(
            matches!(e.unnamed(), FormatError::ProfileMismatch { .. }),
            "{e}"
        );
    }
}

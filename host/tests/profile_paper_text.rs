//! The `paper-text` profile keeps the numbers of veer before risk profiles existed, bit for bit.
//!
//! `data/paper-text-v1.val` is the point-mass validation set shipped before then (format
//! version 1, drawn with `validation build --seed 7` from the pool `pool build --size 1000000
//! --seed 1`): its records, CR included, were written by the old generator and CR code.

use std::path::Path;
use veer_core::dynamics::PointMass;
use veer_core::preset::RiskProfile;
use veer_core::risk::{collision_risk, Grid};
use veer_host::model::ModelKind;
use veer_host::scenario::format::{FileKind, FormatError, RECORD_DATA_LEN};
use veer_host::scenario::generator::Generator;
use veer_host::scenario::pool::ScenarioFile;

fn fixture() -> &'static Path {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/paper-text-v1.val"
    ))
}

fn paper_text() -> PointMass {
    let mut m = PointMass::default();
    m.preset.profile = RiskProfile::PaperText;
    m
}

#[test]
fn a_version_1_file_reads_as_paper_text_only() {
    let bytes = std::fs::read(fixture()).unwrap();
    assert_eq!(
        u16::from_le_bytes([bytes[8], bytes[9]]),
        1,
        "format version 1"
    );
    let kind = Some(FileKind::Validation);
    let model = Some(ModelKind::PointMass);
    let f = ScenarioFile::open_expecting(fixture(), kind, model, RiskProfile::PaperText).unwrap();
    assert_eq!(f.header().profile, RiskProfile::PaperText);
    assert_eq!(f.len(), 2000);
    let e = ScenarioFile::open_expecting(fixture(), kind, model, RiskProfile::Authors).unwrap_err();
    assert!(
        matches!(e.unnamed(), FormatError::ProfileMismatch { .. }),
        "{e}"
    );
}

#[test]
fn paper_text_reproduces_the_old_cr_of_every_record() {
    let f = ScenarioFile::open(fixture()).unwrap();
    let (pt, authors) = (paper_text(), PointMass::default());
    let mut differ = 0;
    for r in f.records() {
        let r = r.unwrap();
        let s = r.scenario().unwrap();
        assert_eq!(
            collision_risk(&pt, &s, &Grid::default()).hits,
            u32::from(r.hits)
        );
        differ +=
            usize::from(collision_risk(&authors, &s, &Grid::default()).hits != u32::from(r.hits));
    }
    // The authors' rule gives other counts for nearly all of them.
    assert!(differ > 1800, "{differ} of 2000 differ under authors");
}

#[test]
fn paper_text_generator_reproduces_old_pool_records() {
    // (index in the seed-1 pool, index in the fixture), found by matching the records of a
    // regenerated pool against the fixture.
    let pairs = [
        (795, 1293),
        (959, 1918),
        (1543, 396),
        (1694, 707),
        (3944, 1232),
        (4528, 1934),
    ];
    let f = ScenarioFile::open(fixture()).unwrap();
    let g = Generator::new(paper_text(), Grid::default(), 1);
    // The old file's 60-byte records are today's without the checksum.
    for (pool_index, set_index) in pairs {
        assert_eq!(
            &g.record(pool_index).to_bytes()[..RECORD_DATA_LEN],
            f.record_bytes(set_index).unwrap(),
            "pool record {pool_index}"
        );
    }
}

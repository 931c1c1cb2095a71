//! JSONL interchange: a lossless round trip, line-numbered errors, CR recomputed on import.

use veer_core::preset::RiskProfile;
use veer_core::risk::Grid;
use veer_host::model::ModelKind;
use veer_host::scenario::jsonl::{self, JsonlError};
use veer_host::scenario::pool::{build_pool, BuildOptions, ScenarioFile};

#[test]
fn export_import_round_trip_is_lossless() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("p.pool");
    let j = dir.path().join("p.jsonl");
    build_pool(&p, &BuildOptions::new(ModelKind::PointMass, 500, 3)).unwrap();
    let pool = ScenarioFile::open(&p).unwrap();
    assert_eq!(jsonl::export(&pool, &j).unwrap(), 500);
    let text = std::fs::read_to_string(&j).unwrap();
    assert_eq!(text.lines().count(), 500);
    let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    for key in [
        "model",
        "agent",
        "obstacles",
        "n_obst",
        "cr",
        "cr_hits",
        "cr_cells",
    ] {
        assert!(first.get(key).is_some(), "{key}");
    }
    let imp = jsonl::import(
        &j,
        Grid::default(),
        Some(ModelKind::PointMass),
        RiskProfile::Authors,
    )
    .unwrap();
    assert!(imp.warnings.is_empty(), "{:?}", imp.warnings);
    assert_eq!(imp.records, pool.read_all().unwrap());
}

fn import_text(text: &str) -> Result<jsonl::Imported, JsonlError> {
    let dir = tempfile::tempdir().unwrap();
    let j = dir.path().join("x.jsonl");
    std::fs::write(&j, text).unwrap();
    jsonl::import(&j, Grid::default(), None, RiskProfile::Authors)
}

const GOOD: &str = r#"{"model":"point-mass","agent":{"x":0,"y":0,"psi":0,"u":1.5,"v":0,"r":0},"obstacles":[{"x":15,"y":0,"heading":3.14159,"speed":1}],"n_obst":1,"cr":1.0,"cr_hits":121,"cr_cells":121}"#;

#[test]
fn import_errors_name_the_line() {
    let obst = r#"{"x":15,"y":0,"heading":3.14,"speed":1}"#;
    let seven = GOOD.replace(
        &GOOD[GOOD.find("[{").unwrap()..GOOD.find("}]").unwrap() + 2],
        &format!("[{}]", [obst; 7].join(",")),
    );
    let msg = |text: String| import_text(&text).unwrap_err().to_string();
    let e = msg(format!("{GOOD}\n\n{seven}\n"));
    assert!(e.contains(":3:") && e.contains("7 obstacles"), "{e}");
    let e = msg(format!(
        "{GOOD}\n{}\n",
        GOOD.replace("\"u\":1.5", "\"u\":NaN")
    ));
    assert!(
        e.contains(":2:") && e.contains("invalid scenario JSON"),
        "{e}"
    );
    // Beyond f32: serde_json (float_roundtrip) refuses it rather than rounding it to ∞.
    let e = msg(GOOD.replace("\"speed\":1", "\"speed\":1e39"));
    assert!(
        e.contains(":1:") && e.contains("number out of range"),
        "{e}"
    );
    let e = msg(GOOD.replace("\"speed\":1", "\"speed\":-1"));
    assert!(e.contains(":1:") && e.contains("obstacle speed"), "{e}");
    let e = msg(GOOD.replace("\"x\":0", "\"x\":2"));
    assert!(e.contains("must start at x = y = psi = v = 0"), "{e}");
    let e = msg(GOOD.replace("\"n_obst\":1", "\"n_obst\":2"));
    assert!(e.contains("n_obst is 2"), "{e}");
    let e = msg(format!("{GOOD}\n{}", GOOD.replace("point-mass", "robot")));
    assert!(e.contains(":2:") && e.contains("one model per file"), "{e}");
    let e = msg(GOOD.replace("point-mass", "tanker"));
    assert!(e.contains("unknown model"), "{e}");
    assert!(matches!(import_text("\n\n"), Err(JsonlError::Empty(_))));
}

#[test]
fn import_recomputes_the_cr_and_warns_on_disagreement() {
    let wrong = GOOD.replace("\"cr_hits\":121", "\"cr_hits\":5");
    let imp = import_text(&format!("{GOOD}\n{wrong}\n")).unwrap();
    assert_eq!(imp.records.len(), 2);
    assert_eq!(imp.records[0].hits, imp.records[1].hits);
    assert_eq!(imp.warnings.len(), 1, "{:?}", imp.warnings);
    assert!(
        imp.warnings[0].starts_with("line 2:"),
        "{}",
        imp.warnings[0]
    );
}

/// Issue 13, defect 9: invalid UTF-8 is reported with its line; a byte-order mark is skipped,
/// and CRLF line ends are accepted.
#[test]
fn utf8_errors_name_the_line_and_a_bom_is_skipped() {
    let p = std::path::Path::new("x.jsonl");
    let import = |b: &[u8]| jsonl::import_bytes(b, p, Grid::default(), None, RiskProfile::Authors);
    let mut bad = format!("{GOOD}\n{GOOD}\n").into_bytes();
    let at = GOOD.len() + 1 + 5;
    bad[at] = 0xFF;
    let e = import(&bad).unwrap_err().to_string();
    assert!(e.contains("x.jsonl:2:") && e.contains("not UTF-8"), "{e}");
    let bom = format!("\u{FEFF}{GOOD}\r\n{GOOD}\r\n");
    assert_eq!(import(bom.as_bytes()).unwrap().records.len(), 2);
}

/// Issue 13, defect 5: what a reader would refuse is neither imported nor written.
#[test]
fn writers_refuse_what_readers_refuse() {
    // Import: an obstacle at x = 1e30 or an agent turning at 1e30 rad/s (the observation's
    // bound is 1e15).
    for (from, to) in [(r#""x":15"#, r#""x":1e30"#), (r#""r":0}"#, r#""r":1e30}"#)] {
        let e = import_text(&GOOD.replace(from, to))
            .unwrap_err()
            .to_string();
        assert!(e.contains(":1:") && e.contains("is beyond ±1e15"), "{e}");
    }
    // Writing: a record with u0 = NaN is refused and nothing is written.
    let dir = tempfile::tempdir().unwrap();
    let good = import_text(GOOD).unwrap().records[0];
    let bad = veer_host::scenario::format::Record {
        u0: f32::NAN,
        ..good
    };
    let header = veer_host::scenario::validation::header(
        ModelKind::PointMass,
        RiskProfile::Authors,
        Grid::default(),
        1,
        2,
    );
    let out = dir.path().join("v.val");
    let e =
        veer_host::scenario::pool::write_scenario_file(&out, &header, &[good, bad]).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("record 1: not a valid scenario: state u is not finite"),
        "{e}"
    );
    assert!(!out.exists());
    // Export: a file edited to hold u0 = NaN is refused by the record's checksum, and with the
    // checksum recomputed, by the scenario's own checks; never exported as `"u":null`.
    use veer_host::scenario::format::{HEADER_LEN, RECORD_DATA_LEN, RECORD_LEN};
    veer_host::scenario::pool::write_scenario_file(&out, &header, &[good, good]).unwrap();
    let mut bytes = std::fs::read(&out).unwrap();
    let at = HEADER_LEN + RECORD_LEN;
    bytes[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&out, &bytes).unwrap();
    let js = dir.path().join("v.jsonl");
    let e = jsonl::export(&ScenarioFile::open(&out).unwrap(), &js).unwrap_err();
    assert!(e.to_string().contains("record 1: checksum mismatch"), "{e}");
    let crc = crc32fast::hash(&bytes[at..at + RECORD_DATA_LEN]);
    bytes[at + RECORD_DATA_LEN..at + RECORD_LEN].copy_from_slice(&crc.to_le_bytes());
    std::fs::write(&out, &bytes).unwrap();
    let e = jsonl::export(&ScenarioFile::open(&out).unwrap(), &js).unwrap_err();
    assert!(
        e.to_string()
            .contains("record 1: not a valid scenario: state u is not finite"),
        "{e}"
    );
    assert!(!js.exists());
}

/// Issue 29 L: a record whose u₀ or r₀ lies outside the range the header declares (the
/// preset's) is refused with its line, where it was imported under a header that contradicted
/// it.
#[test]
fn records_outside_the_headers_ranges_are_refused() {
    let p = ModelKind::PointMass.preset();
    assert!(p.u0.contains(1.5) && p.r0.contains(0.0));
    let msg = |text: String| import_text(&text).unwrap_err().to_string();
    for (from, to, what) in [
        ("\"u\":1.5", "\"u\":-5", "u0 -5"),
        ("\"u\":1.5", "\"u\":1000000", "u0 1000000"),
        ("\"r\":0", "\"r\":3", "r0 3"),
    ] {
        let e = msg(format!("{GOOD}\n{}\n", GOOD.replace(from, to)));
        assert!(
            e.contains(":2:") && e.contains(what) && e.contains("outside the range"),
            "{e}"
        );
    }
}

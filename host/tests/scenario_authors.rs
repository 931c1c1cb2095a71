//! Import of the authors' plain-text layout: the X0 − v·Δt shift, CR recomputation and agreement,
//! and typed errors.

use veer_core::dynamics::PointMass;
use veer_core::preset::RiskProfile;
use veer_core::risk::Grid;
use veer_host::model::ModelKind;
use veer_host::scenario::authors::{self, AuthorsError};
use veer_host::scenario::generator::Generator;

fn import(
    dir: &std::path::Path,
    profile: RiskProfile,
) -> Result<authors::AuthorsImport, AuthorsError> {
    authors::import(dir, ModelKind::PointMass, Grid::default(), profile)
}

fn write_files(dir: &std::path::Path, files: [&str; 7]) {
    for (name, text) in authors::FILES.iter().zip(files) {
        std::fs::write(dir.join(name), text).unwrap();
    }
}

#[test]
fn positions_are_shifted_back_one_step_and_cr_recomputed() {
    let dir = tempfile::tempdir().unwrap();
    // Scenario 1: one obstacle 30 m ahead after the first step, coming head-on at 1.5 m/s: at
    // t = 0 it was at 30 − (−1.5)·0.1 = 30.15 m. Scenario 2: two obstacles, one far away.
    write_files(
        dir.path(),
        [
            "1.5\n1.2\n",
            "0.0\n-0.05\n",
            "30.0\n10.0, 900.0\n",
            "0.0\n-8.0, 900.0\n",
            "-1.5\n0.0, 1.0\n",
            "0.0\n1.0, 1.0\n",
            "0.5\n0.0\n",
        ],
    );
    let imp = import(dir.path(), RiskProfile::Authors).unwrap();
    assert_eq!(imp.records.len(), 2);
    let o = imp.records[0].used_obstacles()[0];
    assert!((o.x - 30.15).abs() < 1e-5 && o.y == 0.0, "{o:?}");
    assert!((o.psi - std::f32::consts::PI).abs() < 1e-6 && (o.speed - 1.5).abs() < 1e-6);
    let r = &imp.records[1];
    assert_eq!((r.n_obst, r.u0, r.r0), (2, 1.2, -0.05));
    let o = r.used_obstacles()[1];
    assert!((o.x - 899.9).abs() < 1e-3 && (o.y - 899.9).abs() < 1e-3);
    assert!((o.speed - 2f32.sqrt()).abs() < 1e-6);
    assert_eq!(imp.stored_hits, vec![61, 0]); // round(0.5 · 121), 0
                                              // The recomputed CR is stored: that of the scenario built by hand at t = 0.
    let by_hand = veer_core::scenario::Scenario::new(
        veer_core::state::State::new(0.0, 0.0, 0.0, 1.5, 0.0, 0.0),
        &[veer_core::obstacle::Obstacle::new(30.15, 0.0, std::f32::consts::PI, 1.5).unwrap()],
    )
    .unwrap();
    let hits = veer_core::risk::collision_risk(&PointMass::default(), &by_hand, &Grid::default());
    assert_eq!(u32::from(imp.records[0].hits), hits.hits);
    assert!(hits.hits > 0);
    assert_eq!(imp.agreement.scenarios, 2);
}

#[test]
fn generated_scenarios_round_trip_through_the_layout() {
    let dir = tempfile::tempdir().unwrap();
    let g = Generator::new(PointMass::default(), Grid::default(), 3);
    let records: Vec<_> = (0..300).map(|i| g.record(i)).collect();
    authors::write(dir.path(), ModelKind::PointMass, &records, 121).unwrap();
    let imp = import(dir.path(), RiskProfile::Authors).unwrap();
    let a = imp.agreement;
    // Positions pass through decimal text and the one-step shift: CR may move by a hit at a
    // boundary, rarely.
    assert!(a.exact >= 294 && a.within_one >= 299, "{a:?}");
    assert!(a.mean_difference.abs() < 0.1, "{a:?}");
    for ((r, back), &stored) in records.iter().zip(&imp.records).zip(&imp.stored_hits) {
        assert_eq!(r.n_obst, back.n_obst);
        assert_eq!(stored, u32::from(r.hits));
        for (o, b) in r.used_obstacles().iter().zip(back.used_obstacles()) {
            assert!((o.x - b.x).abs() < 1e-3 && (o.y - b.y).abs() < 1e-3);
            assert!((o.speed - b.speed).abs() < 1e-5);
        }
    }
    // Under the other profile the same scenarios mostly disagree with the files' CR.
    let paper = import(dir.path(), RiskProfile::PaperText).unwrap();
    assert!(paper.agreement.exact < 100, "{:?}", paper.agreement);
    assert!(
        paper.agreement.mean_difference > 5.0,
        "{:?}",
        paper.agreement
    );
}

#[test]
fn bad_directories_are_typed_errors() {
    let open = |dir: &std::path::Path| import(dir, RiskProfile::Authors);
    let dir = tempfile::tempdir().unwrap();
    assert!(matches!(open(dir.path()), Err(AuthorsError::Io { .. })));
    write_files(
        dir.path(),
        ["1.5\n1.2\n", "0\n", "1\n", "1\n", "1\n", "1\n", "0.1\n"],
    );
    let e = open(dir.path()).unwrap_err();
    assert!(
        matches!(e, AuthorsError::LineCount { file: "R0", .. }),
        "{e}"
    );
    write_files(
        dir.path(),
        ["1.5\n", "0\n", "1,2\n", "1\n", "1\n", "1\n", "0.1\n"],
    );
    let e = open(dir.path()).unwrap_err();
    assert!(e.to_string().contains("obstacle counts differ"), "{e}");
    write_files(
        dir.path(),
        ["NaN\n", "0\n", "1\n", "1\n", "1\n", "1\n", "0.1\n"],
    );
    let e = open(dir.path()).unwrap_err();
    assert!(matches!(e, AuthorsError::Line { line: 1, .. }), "{e}");
    write_files(
        dir.path(),
        [
            "1\n",
            "0\n",
            "1,2,3,4\n",
            "1,2,3,4\n",
            "1,1,1,1\n",
            "1,1,1,1\n",
            "0.1\n",
        ],
    );
    let e = open(dir.path()).unwrap_err();
    assert!(e.to_string().contains("obstacles"), "{e}");
    write_files(
        dir.path(),
        ["1\n", "0\n", "1\n", "1\n", "1\n", "1\n", "1.5\n"],
    );
    let e = open(dir.path()).unwrap_err();
    assert!(e.to_string().contains("not in [0, 1]"), "{e}");
}

/// Issue 25: the authors publish the files as `U0.txt`, `R0.txt`, …; both spellings import the
/// same scenarios, and a directory holding both is refused by name.
#[test]
fn files_named_as_published_with_txt_import_the_same() {
    let files = [
        "1.5\n", "0.0\n", "30.0\n", "0.0\n", "-1.5\n", "0.0\n", "0.5\n",
    ];
    let bare = tempfile::tempdir().unwrap();
    write_files(bare.path(), files);
    let txt = tempfile::tempdir().unwrap();
    for (name, text) in authors::FILES.iter().zip(files) {
        std::fs::write(txt.path().join(format!("{name}.txt")), text).unwrap();
    }
    let a = import(bare.path(), RiskProfile::Authors).unwrap();
    let b = import(txt.path(), RiskProfile::Authors).unwrap();
    assert_eq!(a.records, b.records);
    // A bad line names the file it is in.
    std::fs::write(txt.path().join("CR.txt"), "2.0\n").unwrap();
    let e = import(txt.path(), RiskProfile::Authors)
        .unwrap_err()
        .to_string();
    assert!(e.contains("CR.txt:1") && e.contains("not in [0, 1]"), "{e}");
    std::fs::write(txt.path().join("U0"), "1.5\n").unwrap();
    let e = import(txt.path(), RiskProfile::Authors)
        .unwrap_err()
        .to_string();
    assert!(e.contains("both U0 and U0.txt"), "{e}");
    std::fs::remove_file(txt.path().join("U0")).unwrap();
    std::fs::remove_file(txt.path().join("U0.txt")).unwrap();
    let e = import(txt.path(), RiskProfile::Authors)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no file U0 or U0.txt"), "{e}");
}

/// Issue 29 I: blank lines, a byte-order mark and values beyond f32 are read as a spreadsheet
/// export writes them, and errors name the line of the file they are on.
#[test]
fn blank_lines_bom_and_huge_values_are_reported_by_their_own_line() {
    let dir = tempfile::tempdir().unwrap();
    let good = [
        "1.5\n1.2\n",
        "0\n0\n",
        "1\n2\n",
        "1\n2\n",
        "1\n1\n",
        "1\n1\n",
        "0.1\n0.2\n",
    ];
    write_files(dir.path(), good);
    let plain = import(dir.path(), RiskProfile::Authors).unwrap();
    // The same scenarios with a BOM before U0's first line and blank lines in CR.
    write_files(
        dir.path(),
        [
            "\u{feff}1.5\n1.2\n",
            good[1],
            good[2],
            good[3],
            good[4],
            good[5],
            "\n\n0.1\n\n0.2\n",
        ],
    );
    let spaced = import(dir.path(), RiskProfile::Authors).unwrap();
    assert_eq!(spaced.records, plain.records);
    assert_eq!(spaced.stored_hits, plain.stored_hits);
    // CR's second scenario is on line 5 of CR: the error says so, not "line 2".
    write_files(
        dir.path(),
        [
            good[0],
            good[1],
            good[2],
            good[3],
            good[4],
            good[5],
            "\n\n0.1\n\n1.5\n",
        ],
    );
    let e = import(dir.path(), RiskProfile::Authors).unwrap_err();
    assert!(
        matches!(&e, AuthorsError::Line { line: 5, path, .. } if path.ends_with("CR")),
        "{e}"
    );
    // 1e308 is a finite number, only not an f32 one.
    write_files(
        dir.path(),
        [
            good[0],
            good[1],
            "1\n1e308\n",
            good[3],
            good[4],
            good[5],
            good[6],
        ],
    );
    let e = import(dir.path(), RiskProfile::Authors).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("beyond the range of f32"), "{msg}");
    assert!(matches!(e, AuthorsError::Line { line: 2, .. }), "{msg}");
    write_files(
        dir.path(),
        [
            good[0], good[1], "1\nabc\n", good[3], good[4], good[5], good[6],
        ],
    );
    let msg = import(dir.path(), RiskProfile::Authors)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("`abc` is not a number"), "{msg}");
}

/// Issue 29 L: an agent's u₀ or r₀ outside the preset's ranges (which the imported file's
/// header declares) is refused, naming the file and line it is on.
#[test]
fn values_outside_the_presets_ranges_are_refused_by_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let good = ["1.5\n", "0\n", "1\n", "1\n", "1\n", "1\n", "0.1\n"];
    write_files(dir.path(), good);
    import(dir.path(), RiskProfile::Authors).unwrap();
    let cases: [(usize, &str, &str); 3] = [
        (0, "\n-5\n", "U0"),
        (0, "\n1e6\n", "U0"),
        (1, "\n4\n", "R0"),
    ];
    for (file, text, name) in cases {
        let mut files = good;
        files[file] = text;
        write_files(dir.path(), files);
        let e = import(dir.path(), RiskProfile::Authors).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("outside the range"), "{msg}");
        assert!(
            matches!(&e, AuthorsError::Line { line: 2, path, .. } if path.ends_with(name)),
            "{msg}"
        );
    }
}

//! Pool files: byte-identical resume after an interruption (in process and by killing the CLI),
//! thread independence, and the reader's typed errors.

use std::fs::OpenOptions;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};
use veer_core::preset::RiskProfile;
use veer_core::scenario_file::FileError;
use veer_host::model::ModelKind;
use veer_host::scenario::format::{FormatError, HEADER_LEN, RECORD_LEN};
use veer_host::scenario::generator::Generator;
use veer_host::scenario::pool::{build_pool, BuildOptions, ScenarioFile};

fn truncate(path: &Path, len: u64) {
    OpenOptions::new()
        .write(true)
        .open(path)
        .unwrap()
        .set_len(len)
        .unwrap();
}

#[test]
fn interrupted_and_resumed_build_is_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.pool"), dir.path().join("b.pool"));
    let opts = BuildOptions::new(ModelKind::PointMass, 5000, 77);
    let full = build_pool(&a, &opts).unwrap();
    assert_eq!(
        (full.resumed_from, full.written, full.total),
        (0, 5000, 5000)
    );

    // Interrupted after 2000 records, then torn in the middle of record 1300.
    let part = BuildOptions {
        stop_after: Some(2000),
        threads: Some(1),
        ..opts.clone()
    };
    assert_eq!(build_pool(&b, &part).unwrap().total, 2000);
    truncate(&b, (HEADER_LEN + 1300 * RECORD_LEN + 23) as u64);
    assert!(matches!(
        ScenarioFile::open(&b).map_err(FormatError::into_unnamed),
        Err(FormatError::TornRecord {
            records: 1300,
            extra: 23
        })
    ));
    let r = build_pool(&b, &opts).unwrap();
    assert_eq!((r.resumed_from, r.torn_bytes, r.written), (1300, 23, 3700));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());

    // Rerunning a finished build changes nothing; a different seed or model is refused.
    assert_eq!(build_pool(&b, &opts).unwrap().written, 0);
    let e = build_pool(&b, &BuildOptions::new(ModelKind::PointMass, 5000, 78)).unwrap_err();
    assert!(
        matches!(e.unnamed(), FormatError::HeaderMismatch { diff, .. } if diff.field == "seed"),
        "{e}"
    );
    let e = build_pool(&b, &BuildOptions::new(ModelKind::Robot, 5000, 77)).unwrap_err();
    assert!(
        matches!(e.unnamed(), FormatError::HeaderMismatch { diff, .. } if diff.field == "model"),
        "{e}"
    );
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());

    // A torn header of this very build is rewritten; a foreign short file is refused.
    let c = dir.path().join("c.pool");
    std::fs::write(&c, &std::fs::read(&a).unwrap()[..40]).unwrap();
    build_pool(&c, &opts).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap());
    let d = dir.path().join("d.pool");
    std::fs::write(&d, b"not a pool").unwrap();
    assert!(matches!(
        build_pool(&d, &opts),
        Err(FormatError::File(FileError::BadMagic { .. }))
    ));

    // Records equal the generator's, in order.
    let f = ScenarioFile::open(&a).unwrap();
    let g = Generator::new(
        veer_core::dynamics::PointMass::default(),
        Default::default(),
        77,
    );
    for i in [0, 1, 1023, 1024, 4999] {
        assert_eq!(f.record(i).unwrap(), g.record(i));
    }
}

#[test]
fn thread_count_does_not_change_the_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.pool"), dir.path().join("b.pool"));
    let one = BuildOptions {
        threads: Some(1),
        ..BuildOptions::new(ModelKind::Robot, 3000, 5)
    };
    let two = BuildOptions {
        threads: Some(2),
        ..one.clone()
    };
    build_pool(&a, &one).unwrap();
    build_pool(&b, &two).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn killed_cli_build_resumes_to_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.pool"), dir.path().join("b.pool"));
    let size = 60_000u64;
    let args = |out: &Path| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_veer-train"));
        c.args([
            "pool",
            "build",
            "--model",
            "point-mass",
            "--seed",
            "9",
            "--quiet",
        ])
        .args(["--size", &size.to_string(), "--out"])
        .arg(out);
        c
    };
    let mut child = args(&b).spawn().unwrap();
    let start = Instant::now();
    let goal = (HEADER_LEN + 8_000 * RECORD_LEN) as u64;
    while std::fs::metadata(&b).map_or(0, |m| m.len()) < goal
        && start.elapsed() < Duration::from_secs(30)
        && child.try_wait().unwrap().is_none()
    {
        std::thread::sleep(Duration::from_millis(1));
    }
    let _ = child.kill();
    let _ = child.wait();
    let len = std::fs::metadata(&b).unwrap().len();
    let whole = (len - HEADER_LEN as u64) / RECORD_LEN as u64;
    // Tear the last record in any case (the kill may land between batches).
    if whole > 0 {
        truncate(&b, HEADER_LEN as u64 + (whole - 1) * RECORD_LEN as u64 + 31);
    }
    let out = args(&b).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    build_pool(&a, &BuildOptions::new(ModelKind::PointMass, size, 9)).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn reader_rejects_bad_files_with_typed_errors() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("p.pool");
    build_pool(&p, &BuildOptions::new(ModelKind::PointMass, 10, 1)).unwrap();
    let good = std::fs::read(&p).unwrap();
    let write = |bytes: &[u8]| {
        let q = dir.path().join("q.pool");
        std::fs::write(&q, bytes).unwrap();
        ScenarioFile::open(&q).map_err(FormatError::into_unnamed)
    };
    let mut bad = good.clone();
    bad[..8].copy_from_slice(b"VEERXXXX");
    assert!(matches!(
        write(&bad),
        Err(FormatError::File(FileError::BadMagic { .. }))
    ));
    let mut bad = good.clone();
    bad[8] = 9;
    assert!(matches!(
        write(&bad),
        Err(FormatError::File(FileError::UnsupportedVersion {
            found: 9
        }))
    ));
    let mut bad = good.clone();
    bad[30] ^= 0xff;
    assert!(matches!(
        write(&bad),
        Err(FormatError::File(FileError::HeaderChecksum { .. }))
    ));
    assert!(matches!(
        write(&good[..60]),
        Err(FormatError::File(FileError::TruncatedHeader { len: 60 }))
    ));
    assert!(matches!(
        write(&good[..good.len() - 1]),
        Err(FormatError::TornRecord { .. })
    ));
    let mut bad = good.clone();
    bad[HEADER_LEN + 8] = 0; // N_obst = 0
    assert!(matches!(
        write(&bad)
            .unwrap()
            .record(0)
            .map_err(FormatError::into_unnamed),
        Err(FormatError::BadRecord { index: 0, .. })
    ));
    let authors = RiskProfile::Authors;
    let e = ScenarioFile::open_expecting(&p, None, Some(ModelKind::Kvlcc2), authors).unwrap_err();
    assert!(
        matches!(e.unnamed(), FormatError::ModelMismatch { .. }),
        "{e}"
    );
    assert!(e.to_string().contains("kvlcc2") && e.to_string().contains("point-mass"));
    // A file is never read under another risk profile than its own.
    let e = ScenarioFile::open_expecting(&p, None, None, RiskProfile::PaperText).unwrap_err();
    assert!(
        matches!(e.unnamed(), FormatError::ProfileMismatch { .. }),
        "{e}"
    );
    assert!(e.to_string().contains("--profile authors"), "{e}");
    let missing = ScenarioFile::open(&dir.path().join("none.pool")).unwrap_err();
    assert!(matches!(missing, FormatError::Io { .. }));
    assert_eq!(ScenarioFile::open(&p).unwrap().len(), 10);
}

/// Issue 13, defect 10: a crash that left whole records of zeros at the end (the file extended,
/// the data never written) is repaired on resume, not kept.
#[test]
fn zero_filled_tail_records_are_rewritten_on_resume() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.pool"), dir.path().join("b.pool"));
    let mut opts = BuildOptions::new(ModelKind::PointMass, 3000, 5);
    opts.progress = false;
    build_pool(&a, &opts).unwrap();
    // b: the first 2000 records, then 100 records of zeros.
    let mut half = opts.clone();
    half.size = 2000;
    build_pool(&b, &half).unwrap();
    let len = std::fs::metadata(&b).unwrap().len();
    truncate(&b, len + 100 * RECORD_LEN as u64);
    let r = build_pool(&b, &opts).unwrap();
    assert_eq!((r.repaired, r.resumed_from, r.total), (100, 2000, 3000));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    ScenarioFile::open(&b).unwrap().read_all().unwrap();
}

/// Issue 29 J: a record zeroed in the middle of a pool (not in the last batch, which the tail
/// check compares with the generator) fails its checksum on resume and is written again, so the
/// finished file is the uninterrupted build's; before, the resume went on after it and exited 0.
#[test]
fn a_damaged_record_mid_file_is_rewritten_on_resume() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.pool"), dir.path().join("b.pool"));
    let mut opts = BuildOptions::new(ModelKind::PointMass, 30_000, 8);
    opts.progress = false;
    opts.threads = Some(1);
    build_pool(&a, &opts).unwrap();
    let mut most = opts.clone();
    most.size = 25_000;
    build_pool(&b, &most).unwrap();
    // Record 100 and a byte of record 7000: far before the last batch.
    let mut bytes = std::fs::read(&b).unwrap();
    let at = |i: usize| HEADER_LEN + i * RECORD_LEN;
    bytes[at(100)..at(101)].fill(0);
    bytes[at(7000) + 3] ^= 0x40;
    std::fs::write(&b, &bytes).unwrap();
    assert!(ScenarioFile::open(&b).unwrap().read_all().is_err());
    let r = build_pool(&b, &opts).unwrap();
    assert_eq!((r.repaired, r.resumed_from, r.total), (2, 25_000, 30_000));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // A finished file is checked the same way when the build is run again.
    let mut bytes = std::fs::read(&b).unwrap();
    bytes[at(12_000)..at(12_001)].fill(0);
    bytes[at(5)] ^= 1;
    std::fs::write(&b, &bytes).unwrap();
    let r = build_pool(&b, &opts).unwrap();
    assert_eq!((r.repaired, r.written), (2, 0));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

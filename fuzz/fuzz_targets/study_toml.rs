//! Study files (`veer-train study plan/run/report FILE`): any text is a study or a clear error,
//! never a panic; a study that loads has runs with unique ids, each a configuration `train`
//! accepts, within the grid's bound.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::collections::BTreeSet;
use std::path::Path;
use veer_train::study::Study;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // Relative inputs resolve under a directory that does not exist: nothing is read or built.
    let file = Path::new("/nonexistent/veer-fuzz/study.toml");
    if let Ok(study) = Study::parse(text, file, None) {
        assert!(!study.runs.is_empty() && study.runs.len() <= 100_000);
        let ids: BTreeSet<&str> = study.runs.iter().map(|r| r.id.as_str()).collect();
        assert_eq!(ids.len(), study.runs.len(), "run ids must be unique");
        for r in &study.runs {
            assert!(r.config.steps > 0 && r.config.validate_every > 0);
        }
    }
});

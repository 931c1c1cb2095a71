//! Scenario files (VEERSCEN): the header's decode and bounds, its round trip, and every record
//! (decode, scenario, round trip).
#![no_main]
use libfuzzer_sys::fuzz_target;
use veer_core::scenario_file::{Header, Record, FORMAT_VERSION, MAX_GRID_CELLS};

fuzz_target!(|data: &[u8]| {
    let Ok(h) = Header::decode(data) else { return };
    assert!(h.check().is_ok() && h.cells() >= 1 && h.cells() <= MAX_GRID_CELLS);
    // Written back, in this build's version.
    let written = Header {
        version: FORMAT_VERSION,
        ..h
    };
    assert_eq!(Header::decode(&h.to_bytes()), Ok(written));
    let _ = h.preset_difference(&h.preset());
    let mut i = 0;
    while let Some(b) = h.record_bytes(data, i) {
        if let Ok(r) = Record::from_bytes(b, i as u64, &h) {
            assert!(u32::from(r.hits) <= h.cells());
            if let Ok(s) = r.scenario() {
                let again = Record::of(&s, r.hits);
                assert_eq!(
                    Record::from_bytes(&again.to_bytes(), 0, &written).map(|x| x.scenario()),
                    Ok(Ok(s))
                );
            }
        }
        i += 1;
    }
});

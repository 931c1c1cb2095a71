//! Scenario files (VEERSCEN): the header's decode and bounds, its round trip, and every record
//! (decode, scenario, round trip).
#![no_main]
use libfuzzer_sys::fuzz_target;
use veer_core::scenario_file::{record_bytes, Header, Record, MAX_GRID_CELLS};

fuzz_target!(|data: &[u8]| {
    let Ok(h) = Header::decode(data) else { return };
    assert!(h.check().is_ok() && h.cells() >= 1 && h.cells() <= MAX_GRID_CELLS);
    assert_eq!(Header::decode(&h.to_bytes()), Ok(h));
    let _ = h.preset_difference(&h.preset());
    let mut i = 0;
    while let Some(b) = record_bytes(data, i) {
        if let Ok(r) = Record::from_bytes(b, i as u64, h.cells()) {
            assert!(u32::from(r.hits) <= h.cells());
            if let Ok(s) = r.scenario() {
                let again = Record::of(&s, r.hits);
                assert_eq!(
                    Record::from_bytes(&again.to_bytes(), 0, h.cells()).map(|x| x.scenario()),
                    Ok(Ok(s))
                );
            }
        }
        i += 1;
    }
});

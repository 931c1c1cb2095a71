//! The f32 actor file (VEERACTR): parse, run, and the round trip parse → write → parse.
#![no_main]
use libfuzzer_sys::fuzz_target;
use veer_core::policy::actor::Actor;
use veer_core::policy::weights::{self, Weights};

fuzz_target!(|data: &[u8]| {
    let Ok(w) = Weights::parse(data) else { return };
    let widths = w.widths().to_vec();
    let mut params = Vec::new();
    for l in 0..w.layers() {
        let (ws, bs) = w.layer(l).expect("a parsed layer");
        for c in ws.chunks_exact(4).chain(bs.chunks_exact(4)) {
            params.push(f32::from_le_bytes([c[0], c[1], c[2], c[3]]));
        }
    }
    // Write → parse gives the same network.
    let mut out = vec![0u8; weights::file_len(&widths)];
    weights::write(w.model(), &widths, &params, &mut out).expect("a parsed file is writable");
    let back = Weights::parse(&out).expect("what was written parses");
    assert_eq!(back.widths(), &widths[..]);
    assert_eq!(back.model(), w.model());
    // An actor runs on any input without panicking; finite inputs give finite actions.
    if let Ok(actor) = Actor::from_bytes(data) {
        let n = usize::from(widths[0]);
        let mut y = [0.0f32; 2];
        if actor.forward(&vec![0.5; n], &mut y).is_ok() {
            assert!(y.iter().all(|v| v.is_finite() && v.abs() <= 1.0));
        }
        let _ = actor.forward(&vec![f32::NAN; n], &mut y);
        let _ = actor.forward(&[0.0; 1], &mut y);
    }
});

//! The int8 actor file (VEERQACT): parse and run.
#![no_main]
use libfuzzer_sys::fuzz_target;
use veer_core::policy::quantized::QuantizedActor;
use veer_core::policy::Policy;

fuzz_target!(|data: &[u8]| {
    let Ok(actor) = QuantizedActor::from_bytes(data) else {
        return;
    };
    let n = actor.input_len();
    if let Ok(a) = actor.act(&vec![0.5; n]) {
        assert!(a.au().is_finite() && a.ar().is_finite());
    }
    let _ = actor.act(&vec![f32::INFINITY; n]);
    let _ = actor.act(&[]);
});

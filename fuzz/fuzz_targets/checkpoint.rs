//! TD3 checkpoints (VEERTD3C): any bytes give a typed error or an agent, never a panic, and no
//! allocation beyond the file's size (run with -malloc_limit_mb).
#![no_main]
use libfuzzer_sys::fuzz_target;
use veer_train::td3::Td3;

fuzz_target!(|data: &[u8]| {
    if let Ok(mut agent) = Td3::from_checkpoint(data) {
        let n = agent.obs_dim();
        let a = agent.act(&vec![0.1; n]);
        assert!(a.iter().all(|v| v.is_finite() || v.is_nan()));
        let mut again = Vec::new();
        agent.save(&mut again).expect("save to a Vec");
        let _ = agent.update();
    }
});

//! Writes the seed corpus (fuzz/corpus/<target>/) from the shipped files and small agents:
//! `cargo run --example make_seeds` in fuzz/. Deterministic: the same bytes every run.

use std::fs;
use std::path::Path;
use veer_core::scenario_file::{HEADER_LEN, RECORD_LEN};
use veer_train::td3::{Hyperparameters, Td3};

fn put(target: &str, name: &str, bytes: &[u8]) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("corpus")
        .join(target);
    fs::create_dir_all(&dir).expect("corpus dir");
    fs::write(dir.join(name), bytes).expect("seed written");
}

fn main() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data");
    let read = |name: &str| fs::read(data.join(name)).expect("a shipped file");
    put(
        "actor_f32",
        "point-mass.actor.veer",
        &read("point-mass.actor.veer"),
    );
    for m in ["point-mass", "robot", "kvlcc2"] {
        put(
            "actor_int8",
            &format!("{m}.actor.q8"),
            &read(&format!("{m}.actor.q8")),
        );
    }
    // The header and 12 records of each shipped validation set (libFuzzer's inputs stay small).
    for m in ["point-mass", "robot", "kvlcc2"] {
        let val = read(&format!("{m}.val"));
        put(
            "scenario_file",
            &format!("{m}.val"),
            &val[..HEADER_LEN + 12 * RECORD_LEN],
        );
    }
    // Every committed study file.
    let studies = Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies");
    let mut files: Vec<_> = fs::read_dir(&studies)
        .expect("studies/")
        .map(|e| e.expect("an entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    for f in files {
        let name = f
            .file_name()
            .expect("a file name")
            .to_string_lossy()
            .into_owned();
        put("study_toml", &name, &fs::read(&f).expect("a study file"));
    }
    put(
        "jsonl",
        "two.jsonl",
        br#"{"model":"point-mass","agent":{"x":0,"y":0,"psi":0,"u":1.5,"v":0,"r":0},"obstacles":[{"x":15,"y":0,"heading":3.14159,"speed":1}],"n_obst":1,"cr":1.0,"cr_hits":9,"cr_cells":9}
{"model":"point-mass","agent":{"x":0,"y":0,"psi":0,"u":1.2,"v":0,"r":0.05},"obstacles":[{"x":9,"y":4,"heading":-1.5,"speed":1.2},{"x":20,"y":-3,"heading":2.0,"speed":0.5}],"n_obst":2,"cr":0.5,"cr_hits":4,"cr_cells":9}
"#,
    );
    // The first 12 scenarios of the point-mass validation set in the authors' layout, the seven
    // files' texts joined by NUL bytes (the target's input format).
    let val = read("point-mass.val");
    let (header, records) =
        veer_host::scenario::pool::read_bytes(&val).expect("the shipped validation set");
    let dir = std::env::temp_dir().join("veer-fuzz-authors-seed");
    veer_host::scenario::authors::write(&dir, header.model, &records[..12], header.cells())
        .expect("authors layout written");
    let texts: Vec<String> = veer_host::scenario::authors::FILES
        .iter()
        .map(|f| fs::read_to_string(dir.join(f)).expect("written above"))
        .collect();
    put("authors", "point-mass-12", texts.join("\0").as_bytes());
    fs::remove_dir_all(&dir).expect("temporary directory removed");
    // A small agent, before and after its first updates (replay buffer filled, both moments).
    let hp = Hyperparameters {
        hidden_neurons: 4,
        hidden_layers: 1,
        batch_size: 2,
        replay_size: 6,
        warmup_steps: 3,
        ..Hyperparameters::default()
    };
    let mut agent = Td3::new(3, hp, 1).expect("valid hyperparameters");
    let save = |agent: &Td3, name: &str| {
        let mut b = Vec::new();
        agent.save(&mut b).expect("save");
        put("checkpoint", name, &b);
    };
    save(&agent, "fresh.ckpt");
    let mut s = vec![0.1f32, -0.2, 0.3];
    for t in 0..10 {
        let a = agent.explore(&s);
        let s2: Vec<f32> = s.iter().map(|x| (x + a[0] * 0.1).sin()).collect();
        agent.store(&s, a, a[1], &s2, t % 4 == 3);
        if agent.warmed_up() {
            agent.update();
        }
        s = s2;
    }
    save(&agent, "trained.ckpt");
    for t in ["observation", "controller", "collision_risk"] {
        // 64 bytes of small floats: a plausible state and obstacles to mutate from.
        let seed: Vec<u8> = (0..16u32)
            .flat_map(|i| ((i as f32) * 0.7 - 3.0).to_le_bytes())
            .collect();
        put(t, "floats", &seed);
    }
}

//! The TD3 agent: determinism, bit-exact checkpoint resume, typed checkpoint errors, the export
//! to veer-core's actor, the replay ring, the hyperparameters' TOML form, and a learning check.

use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use veer_core::policy::actor::Actor;
use veer_core::policy::weights;
use veer_train::td3::replay::Replay;
use veer_train::td3::{Hyperparameters, Td3, Td3Error};

fn small_hp() -> Hyperparameters {
    Hyperparameters {
        hidden_neurons: 24,
        warmup_steps: 50,
        batch_size: 8,
        replay_size: 300,
        ..Hyperparameters::default()
    }
}

/// The paper's widths and batch (the AVX2 tiles and their ragged edges as in training), with a
/// short warm-up and a small replay ring that wraps.
fn paper_widths_hp() -> Hyperparameters {
    Hyperparameters {
        warmup_steps: 50,
        replay_size: 300,
        ..Hyperparameters::default()
    }
}

/// A deterministic toy environment of width `obs`: s′ depends on s and a; every 37th step ends.
fn run(agent: &mut Td3, steps: usize, state: &mut Vec<f32>, t0: usize) {
    for t in t0..t0 + steps {
        let a = agent.explore(state);
        let s2: Vec<f32> = state
            .iter()
            .enumerate()
            .map(|(i, x)| (x * 1.3 + a[i % 2] * 0.7 + i as f32 * 0.1).sin())
            .collect();
        let end = t % 37 == 36;
        agent.store(state, a, a[0] - a[1] * 0.5, &s2, end);
        if agent.warmed_up() {
            agent.update();
        }
        *state = s2;
    }
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn checkpoint(agent: &Td3) -> Vec<u8> {
    let mut out = Vec::new();
    agent.save(&mut out).expect("save to a Vec");
    out
}

#[test]
fn same_seed_same_bits_other_seed_other_bits() {
    let mut a = Td3::new(6, small_hp(), 42).unwrap();
    let mut b = Td3::new(6, small_hp(), 42).unwrap();
    let mut c = Td3::new(6, small_hp(), 43).unwrap();
    let (mut sa, mut sb, mut sc) = (vec![0.1; 6], vec![0.1; 6], vec![0.1; 6]);
    run(&mut a, 400, &mut sa, 0);
    run(&mut b, 400, &mut sb, 0);
    run(&mut c, 400, &mut sc, 0);
    assert_eq!(bits(&a.actor_params()), bits(&b.actor_params()));
    assert_eq!(bits(&a.critic_params(1)), bits(&b.critic_params(1)));
    assert_eq!(checkpoint(&a), checkpoint(&b));
    assert_ne!(bits(&a.actor_params()), bits(&c.actor_params()));
}

#[test]
fn absurd_layer_counts_are_refused_without_overflow() {
    // Found by fuzzing the checkpoint reader: `hidden_layers + 1` overflowed.
    for hidden_layers in [0, 4, usize::MAX] {
        let hp = Hyperparameters {
            hidden_layers,
            ..Hyperparameters::default()
        };
        assert!(matches!(
            hp.validate(),
            Err(Td3Error::InvalidHyperparameter(_))
        ));
    }
}

#[test]
fn two_threads_give_the_bits_of_one() {
    // The paper's widths (the AVX2 tiles and their ragged edges as in training), both parities
    // of the policy delay, the replay buffer wrapped.
    let hp = paper_widths_hp();
    let mut one = Td3::new(20, hp.clone(), 9).unwrap();
    let mut two = Td3::new(20, hp, 9).unwrap();
    two.set_threads(2).unwrap();
    assert_eq!((one.threads(), two.threads()), (1, 2));
    let (mut s1, mut s2) = (vec![0.1; 20], vec![0.1; 20]);
    run(&mut one, 401, &mut s1, 0);
    run(&mut two, 401, &mut s2, 0);
    assert!(one.updates() > 300);
    assert_eq!(checkpoint(&one), checkpoint(&two));
    // Quantization-aware training (the actor's gradient stored, not fused into Adam).
    one.set_quantization_aware(true);
    two.set_quantization_aware(true);
    run(&mut one, 40, &mut s1, 401);
    run(&mut two, 40, &mut s2, 401);
    assert_eq!(checkpoint(&one), checkpoint(&two));
    assert_eq!(bits(&one.actor_params()), bits(&two.actor_params()));
    // Back to one thread mid-run: still the same bits.
    two.set_threads(1).unwrap();
    run(&mut one, 10, &mut s1, 441);
    run(&mut two, 10, &mut s2, 441);
    assert_eq!(checkpoint(&one), checkpoint(&two));
    assert!(matches!(
        two.set_threads(3),
        Err(Td3Error::InvalidHyperparameter(_))
    ));
}

#[test]
fn clones_sharing_the_second_thread_update_at_once_with_the_bits_of_one_thread() {
    // A clone shares the agent's worker thread (one update at a time): two clones trained
    // concurrently on two OS threads must each still get the bits of a one-thread twin.
    let hp = paper_widths_hp();
    let mut two = Td3::new(20, hp.clone(), 5).unwrap();
    two.set_threads(2).unwrap();
    let mut other = two.clone();
    assert_eq!(other.threads(), 2);
    let [mut one_a, mut one_b] = [
        Td3::new(20, hp.clone(), 5).unwrap(),
        Td3::new(20, hp, 5).unwrap(),
    ];
    let (sa, sb) = std::thread::scope(|s| {
        let a = s.spawn(|| {
            let mut st = vec![0.1; 20];
            run(&mut two, 300, &mut st, 0);
            checkpoint(&two)
        });
        let b = s.spawn(|| {
            let mut st = vec![-0.3; 20];
            run(&mut other, 300, &mut st, 0);
            checkpoint(&other)
        });
        (a.join().unwrap(), b.join().unwrap())
    });
    run(&mut one_a, 300, &mut vec![0.1; 20], 0);
    run(&mut one_b, 300, &mut vec![-0.3; 20], 0);
    assert_eq!(sa, checkpoint(&one_a));
    assert_eq!(sb, checkpoint(&one_b));
    assert_ne!(sa, sb);
}

#[test]
fn train_save_load_train_is_bit_identical_to_training_straight() {
    // 400 + 300 steps: past the warm-up, past the replay capacity (300: the ring wraps), odd
    // and even update counts around the save.
    for split in [120, 401] {
        let mut straight = Td3::new(6, small_hp(), 7).unwrap();
        let mut s1 = vec![0.2; 6];
        run(&mut straight, split, &mut s1, 0);
        run(&mut straight, 700 - split, &mut s1, split);

        let mut first = Td3::new(6, small_hp(), 7).unwrap();
        let mut s2 = vec![0.2; 6];
        run(&mut first, split, &mut s2, 0);
        let bytes = checkpoint(&first);
        assert_eq!(bytes.len(), first.checkpoint_len());
        drop(first);
        let mut resumed = Td3::load(&mut bytes.as_slice()).expect("load");
        run(&mut resumed, 700 - split, &mut s2, split);

        assert_eq!(straight.steps(), resumed.steps());
        assert_eq!(straight.updates(), resumed.updates());
        assert_eq!(
            bits(&straight.actor_params()),
            bits(&resumed.actor_params())
        );
        assert_eq!(checkpoint(&straight), checkpoint(&resumed), "split {split}");
    }
}

#[test]
fn corrupt_checkpoints_are_typed_errors() {
    let mut agent = Td3::new(4, small_hp(), 3).unwrap();
    let mut s = vec![0.0; 4];
    run(&mut agent, 120, &mut s, 0);
    let good = checkpoint(&agent);
    assert!(Td3::from_checkpoint(&good).is_ok());

    // Every truncation, at a spread of lengths, is an error, never a panic.
    let mut at = 0;
    while at < good.len() {
        let e = Td3::from_checkpoint(&good[..at]).expect_err("truncated");
        assert!(
            matches!(e, Td3Error::Truncated | Td3Error::BadMagic),
            "{at}: {e}"
        );
        at = at * 2 + 1;
    }
    assert!(matches!(
        Td3::from_checkpoint(&good[..good.len() - 1]),
        Err(Td3Error::Truncated)
    ));
    // A flipped bit anywhere after the header is a checksum error.
    for at in [20, 100, good.len() / 2, good.len() - 5, good.len() - 1] {
        let mut bad = good.clone();
        bad[at] ^= 0x10;
        assert!(
            matches!(Td3::from_checkpoint(&bad), Err(Td3Error::Checksum)),
            "{at}"
        );
    }
    let mut bad = good.clone();
    bad[0] = b'X';
    assert!(matches!(
        Td3::from_checkpoint(&bad),
        Err(Td3Error::BadMagic)
    ));
    let mut bad = good.clone();
    bad[8] = 9;
    assert!(matches!(
        Td3::from_checkpoint(&bad),
        Err(Td3Error::UnsupportedVersion(9))
    ));
    let mut long = good.clone();
    long.push(0);
    assert!(matches!(
        Td3::from_checkpoint(&long),
        Err(Td3Error::Corrupt(_))
    ));
    assert!(Td3::from_checkpoint(&[]).is_err());

    // Counters that training cannot make (found by fuzzing: updates = 2⁶⁴ − 1 overflowed the
    // next update), with a valid checksum: refused.
    let pattern: Vec<u8> = [agent.steps(), agent.updates()]
        .iter()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let at = good
        .windows(16)
        .position(|w| w == &pattern[..])
        .expect("the counters")
        + 8;
    for (updates, what) in [
        (u64::MAX, "step counters"),
        (agent.updates() + 1, "optimizer step counts"),
    ] {
        let mut bad = good.clone();
        bad[at..at + 8].copy_from_slice(&updates.to_le_bytes());
        let n = bad.len();
        let crc = crc32fast::hash(&bad[..n - 4]);
        bad[n - 4..].copy_from_slice(&crc.to_le_bytes());
        assert!(
            matches!(Td3::from_checkpoint(&bad), Err(Td3Error::Corrupt(w)) if w == what),
            "{what}"
        );
    }

    // A well-formed checksum over nonsense contents: typed errors too (random bodies).
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..200 {
        let mut bad = good.clone();
        for _ in 0..4 {
            let i = 20 + (rng.next_u64() as usize) % (bad.len() - 24);
            bad[i] = rng.next_u32() as u8;
        }
        let n = bad.len();
        let crc = crc32fast::hash(&bad[..n - 4]);
        bad[n - 4..].copy_from_slice(&crc.to_le_bytes());
        let _ = Td3::from_checkpoint(&bad); // must not panic; Ok only if the bytes were benign
    }
}

#[test]
fn exported_actor_runs_in_veer_core_with_the_same_outputs() {
    let mut agent = Td3::new(20, Hyperparameters::default(), 11).unwrap();
    // Move the weights away from their initialisation a little.
    let mut hp_small = vec![0.3; 20];
    for t in 0..100 {
        let a = agent.explore(&hp_small);
        let s2: Vec<f32> = hp_small
            .iter()
            .map(|x| (x + a[0] * 0.1 + t as f32 * 0.01).cos())
            .collect();
        agent.store(&hp_small, a, a[1], &s2, false);
        hp_small = s2;
    }
    for _ in 0..40 {
        agent.update();
    }
    assert_eq!(agent.actor_widths(), vec![20, 128, 128, 2]);
    let widths = agent.actor_widths();
    let params = agent.actor_params();
    assert_eq!(params.len(), weights::param_count(&widths));
    let mut file = vec![0u8; weights::file_len(&widths)];
    weights::write("point-mass", &widths, &params, &mut file).expect("write");
    assert_eq!(agent.export_actor("point-mass").unwrap(), file);
    let actor = Actor::from_bytes(&file).expect("parse");

    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..1000 {
        let obs: Vec<f32> = (0..20)
            .map(|_| ((rng.next_u32() >> 8) as f32 / 16_777_216.0 * 2.0 - 1.0) * 3.0)
            .collect();
        let mut want = [0.0f32; 2];
        actor.forward(&obs, &mut want).unwrap();
        let got = agent.act(&obs);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() <= 1e-6, "{g} vs {w}");
        }
        // act() sums left to right, veer-core's Actor in eight partial sums (for speed): equal
        // to rounding, within the 1e-6 above, not bit for bit.
    }
}

#[test]
fn batched_forward_matches_veer_core_actor_within_1e6() {
    use veer_train::td3::kernels::Isa;
    use veer_train::td3::mlp::Mlp;
    let agent = Td3::new(20, Hyperparameters::default(), 12).unwrap();
    let file = agent.export_actor("point-mass").unwrap();
    let actor = Actor::from_bytes(&file).unwrap();
    let mlp = Mlp::new(&[20, 128, 128, 2], true);
    let params = mlp.import(&agent.actor_params()).unwrap();
    let bsz = 1000;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let x: Vec<f32> = (0..20 * bsz)
        .map(|_| (rng.next_u32() >> 8) as f32 / 16_777_216.0 * 4.0 - 2.0)
        .collect();
    let mut acts = mlp.acts(bsz);
    mlp.forward(Isa::detect(), &params, &x, &mut acts);
    for j in 0..bsz {
        let obs: Vec<f32> = (0..20).map(|f| x[f * bsz + j]).collect();
        let mut want = [0.0f32; 2];
        actor.forward(&obs, &mut want).unwrap();
        for (o, w) in want.iter().enumerate() {
            let got = acts.out[o * bsz + j];
            assert!((got - w).abs() <= 1e-6, "{got} vs {w}");
        }
    }
}

#[test]
fn replay_ring_wraps_and_keeps_the_newest() {
    let mut r = Replay::new(2, 3);
    for i in 0..5 {
        let f = i as f32;
        r.push(&[f, f], [f, -f], f * 10.0, &[f + 1.0, f + 1.0], i == 4);
        assert_eq!(r.len(), (i + 1).min(3));
    }
    assert_eq!(r.cursor(), 2);
    // Slots: 0 ← push 3, 1 ← push 4, 2 ← push 2.
    let order: Vec<f32> = (0..3).map(|i| r.get(i).unwrap().r).collect();
    assert_eq!(order, vec![30.0, 40.0, 20.0]);
    let t = r.get(1).unwrap();
    assert_eq!(
        (t.s, t.a, t.s2, t.terminal),
        (&[4.0, 4.0][..], &[4.0, -4.0][..], &[5.0, 5.0][..], true)
    );
    assert!(!r.get(0).unwrap().terminal);
    assert!(r.get(3).is_none());
}

#[test]
fn update_waits_for_one_batch() {
    let mut agent = Td3::new(3, small_hp(), 1).unwrap();
    for i in 0..7 {
        agent.store(&[0.0; 3], [0.0, 0.0], 0.0, &[0.0; 3], false);
        assert!(agent.update().is_none(), "{i}");
    }
    agent.store(&[0.0; 3], [0.0, 0.0], 0.0, &[0.0; 3], false);
    let l = agent.update().expect("a batch of 8");
    assert!(
        l.actor.is_none(),
        "policy delay 2: no actor step on the first update"
    );
    assert!(agent.update().unwrap().actor.is_some());
}

#[test]
fn hyperparameters_default_to_the_paper_and_read_from_toml() {
    let hp = Hyperparameters::default();
    assert_eq!(
        (
            hp.gamma,
            hp.batch_size,
            hp.replay_size,
            hp.lr_actor,
            hp.lr_critic,
            hp.tau
        ),
        (0.99, 32, 100_000, 1e-4, 1e-4, 0.001)
    );
    assert_eq!((hp.target_noise, hp.target_noise_clip), (0.2, 0.5));
    assert_eq!(
        (hp.hidden_layers, hp.hidden_neurons, hp.policy_delay),
        (2, 128, 2)
    );
    assert_eq!(
        (hp.exploration_noise, hp.warmup_steps, hp.updates_per_step),
        (0.1, 5000, 1)
    );
    let text = toml::to_string(&hp).unwrap();
    assert_eq!(toml::from_str::<Hyperparameters>(&text).unwrap(), hp);
    let partial: Hyperparameters = toml::from_str("batch_size = 64\ntau = 0.005\n").unwrap();
    assert_eq!(
        (partial.batch_size, partial.tau, partial.gamma),
        (64, 0.005, 0.99)
    );
    assert!(toml::from_str::<Hyperparameters>("bach_size = 64\n").is_err());
    let bad = Hyperparameters {
        tau: 0.0,
        ..hp.clone()
    };
    assert!(matches!(
        Td3::new(20, bad, 0),
        Err(Td3Error::InvalidHyperparameter(_))
    ));
    let bad = Hyperparameters {
        hidden_neurons: 300,
        ..hp
    };
    assert!(Td3::new(20, bad, 0).is_err());
}

/// A one-step task whose best action is known: s ~ U[−1, 1], r = −(a_u − s/2)² − (a_r + 0.3)²,
/// every transition terminal (so Q = r). The policy must move to μ(s) ≈ (s/2, −0.3).
#[test]
fn learns_a_one_step_task_with_a_known_optimum() {
    let hp = Hyperparameters {
        hidden_neurons: 32,
        lr_actor: 1e-3,
        lr_critic: 1e-3,
        tau: 0.01,
        warmup_steps: 500,
        replay_size: 10_000,
        ..Hyperparameters::default()
    };
    let mut agent = Td3::new(1, hp, 5).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut state = || [(rng.next_u32() >> 8) as f32 / 16_777_216.0 * 2.0 - 1.0];
    let error = |agent: &Td3| {
        let mut e = 0.0;
        for i in 0..21 {
            let s = i as f32 / 10.0 - 1.0;
            let a = agent.act(&[s]);
            e += (a[0] - s / 2.0).powi(2) + (a[1] + 0.3).powi(2);
        }
        e / 21.0
    };
    let before = error(&agent);
    for _ in 0..4000 {
        let s = state();
        let a = agent.explore(&s);
        let r = -(a[0] - s[0] / 2.0).powi(2) - (a[1] + 0.3).powi(2);
        agent.store(&s, a, r, &state(), true);
        if agent.warmed_up() {
            agent.update();
        }
    }
    let after = error(&agent);
    assert!(
        after < 0.01 && after < before / 5.0,
        "before {before}, after {after}"
    );
}

#[test]
fn quantization_aware_training_acts_learns_and_exports_on_the_int8_grid() {
    let hp = Hyperparameters {
        warmup_steps: 50,
        ..Hyperparameters::default()
    };
    let mut plain = Td3::new(20, hp.clone(), 3).unwrap();
    let mut qat = Td3::new(20, hp.clone(), 3).unwrap();
    qat.set_quantization_aware(true);
    assert!(qat.quantization_aware());
    let (mut sp, mut sq) = (vec![0.2; 20], vec![0.2; 20]);
    run(&mut plain, 300, &mut sp, 0);
    run(&mut qat, 300, &mut sq, 0);

    // Whether an agent's exported actor has every weight row on its int8 grid.
    let exported_on_grid = |agent: &Td3| {
        let file = agent.export_actor("point-mass").unwrap();
        veer_train::quantize::on_int8_grid(
            &veer_train::export::ActorParams::from_weights_file(&file).unwrap(),
        )
    };
    assert!(exported_on_grid(&qat));
    assert!(!exported_on_grid(&plain));
    let file = qat.export_actor("point-mass").unwrap();
    // It acts as the exported (grid) actor does.
    let actor = Actor::from_bytes(&file).unwrap();
    let mut want = [0.0f32; 2];
    actor.forward(&sq, &mut want).unwrap();
    let got = qat.act(&sq);
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() <= 1e-6, "{g} vs {w}");
    }
    // It learned (the grid moved off the initial one) and is deterministic.
    let mut fresh = Td3::new(20, hp.clone(), 3).unwrap();
    fresh.set_quantization_aware(true);
    assert_ne!(bits(&fresh.actor_params()), bits(&qat.actor_params()));
    let mut again = Td3::new(20, hp, 3).unwrap();
    again.set_quantization_aware(true);
    let mut sa = vec![0.2; 20];
    run(&mut again, 300, &mut sa, 0);
    assert_eq!(checkpoint(&again), checkpoint(&qat));
    // Off again: acts with θ, which is not on the grid.
    qat.set_quantization_aware(false);
    assert!(!exported_on_grid(&qat));
}

/// The annealing's knob: an update's parameter step is proportional to the learning-rate scale
/// (Adam's step is −lr · m̂ / (√v̂ + ε)), and at scale 0 the networks stay where they are.
#[test]
fn the_learning_rate_scale_scales_every_step() {
    let mut agent = Td3::new(6, small_hp(), 3).unwrap();
    let mut state = vec![0.1; 6];
    run(&mut agent, 200, &mut state, 0);
    let before = (agent.actor_params(), agent.critic_params(0));
    // Two updates: the second one holds an actor step (policy delay 2).
    let stepped = |scale: f64| {
        let mut a = agent.clone();
        a.set_lr_scale(scale);
        a.update().unwrap();
        a.update().unwrap();
        (a.actor_params(), a.critic_params(0))
    };
    let (full, half, none) = (stepped(1.0), stepped(0.5), stepped(0.0));
    assert_eq!(bits(&none.0), bits(&before.0));
    assert_eq!(bits(&none.1), bits(&before.1));
    for (full, half, before) in [(&full.0, &half.0, &before.0), (&full.1, &half.1, &before.1)] {
        let mut moved = 0;
        for ((f, h), b) in full.iter().zip(half).zip(before) {
            let (df, dh) = (f - b, h - b);
            // The first step of each is the same apart from the rate; after it the two runs'
            // moments see slightly other gradients, hence the relative tolerance.
            assert!(
                (dh - 0.5 * df).abs() <= 0.05 * df.abs() + 1e-7,
                "{df} vs {dh}"
            );
            moved += usize::from(df != 0.0);
        }
        assert!(moved > full.len() / 2, "{moved} of {} moved", full.len());
    }
}

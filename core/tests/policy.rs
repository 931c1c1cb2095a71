//! The weights format and the f32 actor against a straightforward f64 reference.

use proptest::prelude::*;
use veer_core::policy::actor::Actor;
use veer_core::policy::weights::{self, Weights};
use veer_core::policy::Policy;
use veer_core::Error;

/// Deterministic pseudo-random parameters in [−0.2, 0.2) (veer-testkit's LCG).
fn params(n: usize, seed: u64) -> Vec<f32> {
    let mut rng = veer_testkit::Lcg(seed);
    (0..n).map(|_| rng.centered() * 0.4).collect()
}

fn file(widths: &[u16], p: &[f32]) -> Vec<u8> {
    let mut out = vec![0u8; weights::file_len(widths)];
    let n = weights::write("point-mass", widths, p, &mut out).unwrap();
    assert_eq!(n, out.len());
    out
}

fn reference(widths: &[u16], p: &[f32], x: &[f32]) -> Vec<f64> {
    let mut a: Vec<f64> = x.iter().map(|&v| v as f64).collect();
    let mut at = 0;
    let layers = widths.len() - 1;
    for l in 0..layers {
        let (n_in, n_out) = (widths[l] as usize, widths[l + 1] as usize);
        let w = &p[at..at + n_in * n_out];
        let b = &p[at + n_in * n_out..at + n_in * n_out + n_out];
        at += n_in * n_out + n_out;
        a = (0..n_out)
            .map(|j| {
                let z = b[j] as f64
                    + (0..n_in)
                        .map(|i| w[j * n_in + i] as f64 * a[i])
                        .sum::<f64>();
                if l + 1 == layers {
                    z.tanh()
                } else {
                    z.max(0.0)
                }
            })
            .collect();
    }
    a
}

#[test]
fn round_trip_and_forward_match_the_reference() {
    let widths = [20u16, 128, 128, 2];
    let p = params(weights::param_count(&widths), 7);
    let bytes = file(&widths, &p);
    let w = Weights::parse(&bytes).unwrap();
    assert_eq!(w.widths(), &widths);
    assert_eq!(w.model(), "point-mass");
    let actor = Actor::new(w).unwrap();
    assert_eq!(actor.input_len(), 20);
    let mut worst = 0.0f64;
    for k in 0..200 {
        let x = params(20, 1000 + k)
            .iter()
            .map(|v| v * 10.0)
            .collect::<Vec<_>>();
        let mut y = [0.0f32; 2];
        actor.forward(&x, &mut y).unwrap();
        let r = reference(&widths, &p, &x);
        worst = worst
            .max((y[0] as f64 - r[0]).abs())
            .max((y[1] as f64 - r[1]).abs());
        let a = actor.act(&x).unwrap();
        assert_eq!((a.au(), a.ar()), (y[0], y[1]));
    }
    assert!(worst < 1e-5, "{worst}");
}

#[test]
fn typed_errors_for_bad_files() {
    let widths = [21u16, 16, 2];
    let p = params(weights::param_count(&widths), 3);
    let good = file(&widths, &p);
    assert!(Weights::parse(&good).is_ok());

    let mut bad = good.clone();
    bad[0] = b'X';
    assert_eq!(Weights::parse(&bad), Err(Error::BadMagic));
    let mut bad = good.clone();
    bad[8] = 2;
    assert_eq!(
        Weights::parse(&bad),
        Err(Error::UnsupportedVersion { found: 2 })
    );
    // Every truncation is a typed error.
    for n in 0..good.len() {
        assert!(Weights::parse(&good[..n]).is_err(), "prefix {n}");
    }
    assert_eq!(
        Weights::parse(&good[..good.len() - 1]),
        Err(Error::Truncated)
    );
    // A flipped payload bit fails the checksum.
    let mut bad = good.clone();
    let mid = good.len() / 2;
    bad[mid] ^= 0x10;
    assert_eq!(Weights::parse(&bad), Err(Error::Checksum));
    // Trailing bytes are a shape error, not silently ignored.
    let mut long = good.clone();
    long.push(0);
    assert_eq!(Weights::parse(&long), Err(Error::BadShape));
    // Writer refuses impossible shapes.
    let mut out = vec![0u8; 4096];
    assert_eq!(
        weights::write("x", &[20, 0, 2], &[], &mut out),
        Err(Error::BadShape)
    );
    assert_eq!(
        weights::write("x", &[20, 2], &[0.0; 3], &mut out),
        Err(Error::BadShape)
    );
    // An actor needs two outputs and the right input length.
    let three = file(&[4, 3], &params(15, 1));
    assert_eq!(Actor::from_bytes(&three).map(|_| ()), Err(Error::BadShape));
    let actor = Actor::from_bytes(&good).unwrap();
    assert_eq!(
        actor.act(&[0.0; 20]),
        Err(Error::WrongInputLen {
            expected: 21,
            given: 20
        })
    );
    let mut nan = [0.0f32; 21];
    nan[3] = f32::NAN;
    assert!(matches!(actor.act(&nan), Err(Error::NonFinite(_))));
}

proptest! {
    #[test]
    fn parsing_arbitrary_bytes_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..200), magic in any::<bool>()) {
        let mut bytes = bytes;
        if magic && bytes.len() >= 12 {
            bytes[..8].copy_from_slice(&weights::MAGIC);
            bytes[8] = 1;
            bytes[9] = 0;
        }
        let _ = Weights::parse(&bytes);
    }
}

//! A run's `pool_records = n` trains on the first n records of its pool, as if on the pool of
//! that seed and size n: checked here against a second, separately built pool of size n.

use veer_core::preset::RiskProfile;
use veer_host::model::ModelKind;
use veer_host::scenario::format::Identity;
use veer_host::scenario::pool::{build_pool, BuildOptions, ScenarioFile};
use veer_host::scenario::sampler::{CrDistribution, ObstacleRatio, PoolIndex, SamplerError};
use veer_host::scenario::source::PoolSampler;

#[test]
fn first_records_of_a_pool_are_the_smaller_pool() {
    let dir = tempfile::tempdir().unwrap();
    let (big, small) = (dir.path().join("big.pool"), dir.path().join("small.pool"));
    let (n_big, n_small) = (3000, 1200);
    build_pool(&big, &BuildOptions::new(ModelKind::PointMass, n_big, 9)).unwrap();
    build_pool(&small, &BuildOptions::new(ModelKind::PointMass, n_small, 9)).unwrap();
    let (fb, fs) = (
        ScenarioFile::open(&big).unwrap(),
        ScenarioFile::open(&small).unwrap(),
    );
    for i in 0..n_small {
        assert_eq!(
            fb.record(i).unwrap().to_bytes(),
            fs.record(i).unwrap().to_bytes(),
            "record {i}"
        );
    }

    // The index of the prefix is the index of the small pool, bucket for bucket.
    let (prefix, whole) = (
        PoolIndex::build_first(&fb, n_small).unwrap(),
        PoolIndex::build(&fs).unwrap(),
    );
    let cells = fb.header().cells() as usize;
    for n in 1..=3 {
        for hits in 0..=cells {
            assert_eq!(
                prefix.bucket(n, hits),
                whole.bucket(n, hits),
                "N {n}, {hits} hits"
            );
        }
    }
    assert!(matches!(
        PoolIndex::build_first(&fs, n_small + 1),
        Err(SamplerError::PrefixTooLong { asked, records }) if asked == n_small + 1 && records == n_small
    ));

    // Episodes drawn from the prefix are those drawn from the small pool.
    let cr = CrDistribution::parse("uniform").unwrap();
    let ratio = ObstacleRatio::parse("1/2/4").unwrap();
    let open = |path, records| {
        let (m, p) = (ModelKind::PointMass, RiskProfile::Authors);
        PoolSampler::open(path, m, p, (&cr, &ratio), records, 5).unwrap()
    };
    let (a, b) = (open(&big, Some(n_small)), open(&small, None));
    let whole_big = open(&big, None);
    let mut differs_from_whole = 0;
    for e in 0..2000 {
        let (da, sa) = a.scenario(e).unwrap();
        let (db, sb) = b.scenario(e).unwrap();
        assert_eq!((da, sa), (db, sb), "episode {e}");
        assert!(da.index < n_small);
        differs_from_whole += usize::from(whole_big.scenario(e).unwrap().0 != da);
    }
    // The whole big pool draws other records (the test would pass vacuously otherwise).
    assert!(differs_from_whole > 1000, "{differs_from_whole}");

    // The identity a training records, taken in the indexing pass, is that of the records it
    // draws from: the prefix's is the small pool's, and the whole pool's another.
    let of = |f: &ScenarioFile, n: usize| Identity::of(f.read_all().unwrap().into_iter().take(n));
    assert_eq!(a.identity(), of(&fs, n_small as usize));
    assert_eq!(a.identity(), b.identity());
    assert_eq!(whole_big.identity(), of(&fb, n_big as usize));
    assert_ne!(whole_big.identity(), a.identity());
    assert_eq!(a.identity().records, n_small);
}

//! Chi-square goodness of fit of the sampler against its target joint distribution
//! (N_obst × CR level) on a small point-mass pool, for all 7 × 3 + 5 distributions and without
//! renormalisation; a wrong target must be rejected.

use veer_host::model::ModelKind;
use veer_host::scenario::pool::{build_pool, BuildOptions, ScenarioFile};
use veer_host::scenario::sampler::{CrDistribution, ObstacleRatio, PoolIndex, Sampler};
use veer_train::gof::SamplerFit;
use veer_train::stats::{chi_square, Gof};

const DRAWS: u64 = 200_000;

fn pool() -> (tempfile::TempDir, PoolIndex) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pm.pool");
    build_pool(
        &path,
        &BuildOptions::new(ModelKind::PointMass, 100_000, 2024),
    )
    .unwrap();
    let f = ScenarioFile::open(&path).unwrap();
    (dir, PoolIndex::build(&f).unwrap())
}

/// Draw counts flattened over (n, hits), and the sampler's own target, flattened alike
/// (veer-train's `SamplerFit`, what `scenarios sample` prints). Panics if the sampler had to
/// renormalise (a level or an N missing from the pool) or drew outside a cell's bucket.
fn draw(ix: &PoolIndex, cr: &str, ratio: &str, seed: u64) -> (Vec<u64>, Vec<f64>) {
    let name = format!("{cr} {ratio}");
    let cr = CrDistribution::parse(cr).unwrap();
    let ratio = ObstacleRatio::parse(ratio).unwrap();
    let mut s = Sampler::new_quiet(ix.clone(), &cr, &ratio, seed).unwrap();
    assert!(s.warnings().is_empty(), "{name}: {:?}", s.warnings());
    // The bucket check on a replay of the same stream (draws are a pure function of the seed).
    let mut replay = s.clone();
    for _ in 0..1000 {
        let d = replay.draw();
        assert!(ix
            .bucket(d.n_obst.into(), d.hits.into())
            .contains(&(d.index as u32)));
    }
    let fit = SamplerFit::draw(&mut s, DRAWS, false);
    (fit.counts, fit.target)
}

fn report(what: &str, g: &Gof) {
    println!(
        "{what:<28} chi2 = {:>10.2}  df = {:>3}  p = {:.4e}",
        g.statistic, g.df, g.p_value
    );
}

#[test]
fn sampler_matches_its_target_and_rejects_a_wrong_one() {
    let (_dir, ix) = pool();
    // Every named distribution with every ratio, and the five bins: under the authors' profile the
    // pool holds every (N_obst, level) cell, so none needs renormalising (`draw` checks).
    let named = [
        "mu0-s0.2", "mu0-s0.3", "mu0-s0.5", "uniform", "mu1-s0.5", "mu1-s0.3", "mu1-s0.2",
    ];
    let mut cases: Vec<(&str, &str)> = named
        .iter()
        .flat_map(|&cr| ["1/2/4", "1/1/1", "4/2/1"].map(|r| (cr, r)))
        .collect();
    cases.extend(
        [
            "bin0-0.2",
            "bin0.2-0.4",
            "bin0.4-0.6",
            "bin0.6-0.8",
            "bin0.8-1",
        ]
        .map(|b| (b, "1/1/1")),
    );
    assert_eq!(cases.len(), 7 * 3 + 5);
    for (k, (cr, ratio)) in cases.iter().enumerate() {
        let (counts, target) = draw(&ix, cr, ratio, 100 + k as u64);
        let g = chi_square(&counts, &target);
        report(&format!("{cr} {ratio}"), &g);
        assert!(g.p_value > 1e-3, "{cr} {ratio}: {g:?}");
        assert!(
            g.df > 10,
            "{cr} {ratio}: too few bins for a meaningful test ({g:?})"
        );
    }
    // Wrong targets: draws from mu1-s0.2 against uniform's target, and from ratio 1/1/1 against
    // 1/2/4's.
    let (counts, _) = draw(&ix, "mu1-s0.2", "1/1/1", 7);
    let (_, wrong) = draw(&ix, "uniform", "1/1/1", 8);
    let g = chi_square(&counts, &wrong);
    report("mu1-s0.2 vs uniform", &g);
    assert!(g.p_value < 1e-3, "{g:?}");
    let (counts, _) = draw(&ix, "uniform", "1/1/1", 9);
    let (_, wrong) = draw(&ix, "uniform", "1/2/4", 10);
    let g = chi_square(&counts, &wrong);
    report("ratio 1/1/1 vs 1/2/4", &g);
    assert!(g.p_value < 1e-3, "{g:?}");
}

#[test]
fn sampler_is_seeded() {
    let mut ix = PoolIndex::new(121);
    for i in 0..1000u32 {
        ix.push(i, 1 + (i % 3) as u8, (1 + i % 120) as u16);
    }
    let cr = CrDistribution::Uniform;
    let r = ObstacleRatio([1.0, 2.0, 4.0]);
    let a: Vec<_> = {
        let mut s = Sampler::new_quiet(ix.clone(), &cr, &r, 5).unwrap();
        (0..100).map(|_| s.draw()).collect()
    };
    let mut s = Sampler::new_quiet(ix.clone(), &cr, &r, 5).unwrap();
    assert!(a.iter().all(|d| *d == s.draw()));
    let mut t = Sampler::new_quiet(ix, &cr, &r, 6).unwrap();
    assert!(a.iter().any(|d| *d != t.draw()));
}

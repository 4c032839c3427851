//! Known answers for the optimisers on standard functions in 18 dimensions (the 23-DOF robot's
//! problem size: 6 leg angles x 3 key poses), started at x = 3 with spread 1 inside [-5, 5]:
//! the default eda reaches 1e-8 where a full covariance is needed, its median beats PBILc's by
//! orders of magnitude at the same budget, it never evaluates outside the box yet finds an
//! optimum on its edge, and a run is bit-for-bit the same for any number of threads.

use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use re_gait::optim::{
    GaussianEda, GaussianEdaSettings, Optimizer, Pbilc, PbilcSettings, Problem, RunResult,
    RunSettings, Score, Silent, run,
};
use std::sync::Mutex;

const DIM: usize = 18;
const START: f64 = 3.0;
const BOUND: f64 = 5.0;
const SIGMA0: f64 = 1.0;
/// The default eda's population (`OptimizerParams::default()`).
const P: usize = 20;

#[derive(Clone, Copy, Debug)]
enum Kind {
    Sphere,
    /// Condition 1e4 after a fixed rotation: the variables interact.
    RotatedEllipsoid,
    /// The sphere centred at 7 in the first 6 variables: outside the box, so the optimum in
    /// the box lies on its edge (x_i = 5).
    OutsideSphere,
}

/// A standard function as a [`Problem`]; it remembers how far any evaluated point lay outside
/// the box.
struct Standard {
    kind: Kind,
    rotation: DMatrix<f64>,
    initial: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    worst_outside: Mutex<f64>,
}

impl Standard {
    fn new(kind: Kind) -> Standard {
        Standard {
            kind,
            rotation: rotation(DIM, 7),
            initial: vec![START; DIM],
            lower: vec![-BOUND; DIM],
            upper: vec![BOUND; DIM],
            worst_outside: Mutex::new(0.0),
        }
    }

    fn value(&self, x: &[f64]) -> f64 {
        let n = x.len();
        let weight = |i: usize, cond: f64| cond.powf(i as f64 / (n - 1) as f64);
        match self.kind {
            Kind::Sphere => x.iter().map(|v| v * v).sum(),
            Kind::RotatedEllipsoid => {
                let y = &self.rotation * DVector::from_column_slice(x);
                y.iter()
                    .enumerate()
                    .map(|(i, v)| weight(i, 1e4) * v * v)
                    .sum()
            }
            Kind::OutsideSphere => x
                .iter()
                .enumerate()
                .map(|(i, v)| if i < 6 { (v - 7.0).powi(2) } else { v * v })
                .sum(),
        }
    }

    /// The optimum within the box.
    fn best_value(&self) -> f64 {
        match self.kind {
            Kind::OutsideSphere => 6.0 * 4.0,
            _ => 0.0,
        }
    }
}

/// A fixed orthogonal matrix: the Q of a seeded Gaussian matrix.
fn rotation(n: usize, seed: u64) -> DMatrix<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    let m = DMatrix::from_fn(n, n, |_, _| rng.sample::<f64, _>(StandardNormal));
    m.qr().q()
}

impl Problem for Standard {
    type Scratch = ();
    type Eval = Score;

    fn dim(&self) -> usize {
        DIM
    }

    fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.lower, &self.upper)
    }

    fn initial(&self) -> &[f64] {
        &self.initial
    }

    fn scratch(&self) {}

    fn evaluate(&self, x: &[f64], _: &mut ()) -> Score {
        let outside = x
            .iter()
            .map(|v| (v.abs() - BOUND).max(0.0))
            .fold(0.0, f64::max);
        if let Ok(mut w) = self.worst_outside.lock() {
            *w = w.max(outside);
        }
        Score {
            cost: self.value(x) - self.best_value(),
            feasible: true,
        }
    }
}

type Made = (Box<dyn Optimizer>, usize);

fn pbilc(p: &Standard, learning_rate: f64) -> Made {
    let settings = PbilcSettings {
        population: 40,
        selected: 20,
        learning_rate,
    };
    let opt = Pbilc::new(settings, &p.initial, &[SIGMA0; DIM], &p.lower, &p.upper);
    (Box::new(opt), 40)
}

/// The default eda, as `OptimizerParams::default()` configures it.
fn eda(p: &Standard) -> Made {
    let settings = re_gait::app::params::OptimizerParams::default().eda();
    assert_eq!(settings.population, P, "the default population");
    let opt = GaussianEda::new(settings, &p.initial, &[SIGMA0; DIM], &p.lower, &p.upper)
        .expect("valid settings");
    (Box::new(opt), P)
}

/// `budget` evaluations (plus the initial point) of `opt`, which samples `population` a time.
fn solve(
    p: &Standard,
    (mut opt, population): (Box<dyn Optimizer>, usize),
    budget: usize,
    seed: u64,
    threads: usize,
) -> RunResult {
    let settings = RunSettings {
        iterations: (budget / population) as u32,
        seed,
        threads,
        tracked: 0,
    };
    run(p, opt.as_mut(), &settings, &mut Silent)
}

/// Final costs over seeds 1..=`seeds`.
fn finals(kind: Kind, make: &dyn Fn(&Standard) -> Made, budget: usize, seeds: u64) -> Vec<f64> {
    let p = Standard::new(kind);
    let mut v: Vec<f64> = (1..=seeds)
        .map(|seed| solve(&p, make(&p), budget, seed, 1).best.eval.cost)
        .collect();
    v.sort_by(f64::total_cmp);
    v
}

fn median(v: &[f64]) -> f64 {
    0.5 * (v[(v.len() - 1) / 2] + v[v.len() / 2])
}

#[test]
fn eda_reaches_1e_minus_8_on_sphere_and_rotated_ellipsoid() {
    for (kind, budget) in [(Kind::Sphere, 4_000), (Kind::RotatedEllipsoid, 16_000)] {
        let v = finals(kind, &eda, budget, 5);
        assert!(
            v.iter().all(|c| *c < 1e-8),
            "{kind:?} after {budget} evaluations: {v:?}"
        );
    }
}

#[test]
fn eda_median_beats_pbilc_at_the_same_budget() {
    for kind in [Kind::Sphere, Kind::RotatedEllipsoid] {
        let ours = median(&finals(kind, &eda, 4_000, 5));
        for alpha in [0.1, 0.01] {
            let theirs = median(&finals(kind, &|p| pbilc(p, alpha), 4_000, 5));
            assert!(
                ours * 1e3 < theirs,
                "{kind:?}: eda median {ours:e} vs PBILc alpha {alpha} {theirs:e}"
            );
        }
    }
}

/// The box is handled without resampling or reflection: candidates are clamped into it, the
/// model learns from the unclamped samples with a quadratic penalty. On an edge optimum this
/// converges, but more slowly than inside (the penalty also ranks).
#[test]
fn eda_evaluates_inside_the_box_and_finds_an_optimum_on_its_edge() {
    let p = Standard::new(Kind::OutsideSphere);
    for seed in 1..=3 {
        let r = solve(&p, eda(&p), 16_000, seed, 2);
        assert!(r.best.eval.cost < 1e-4, "seed {seed}: {}", r.best.eval.cost);
        for (i, x) in r.best.x.iter().enumerate() {
            let want = if i < 6 { BOUND } else { 0.0 };
            assert!((x - want).abs() < 1e-2, "seed {seed}: x[{i}] = {x}");
        }
    }
    let outside = *p.worst_outside.lock().expect("lock");
    assert_eq!(outside, 0.0, "a candidate was evaluated outside the box");
}

#[test]
fn eda_run_is_the_same_for_any_thread_count() {
    let p = Standard::new(Kind::RotatedEllipsoid);
    let bits = |r: &RunResult| {
        let x: Vec<u64> = r.best.x.iter().map(|v| v.to_bits()).collect();
        let h: Vec<(u64, u64, u64)> = r
            .history
            .iter()
            .map(|h| {
                (
                    h.best.to_bits(),
                    h.mean.to_bits(),
                    h.tracked_sigma.to_bits(),
                )
            })
            .collect();
        (x, h)
    };
    let a = solve(&p, eda(&p), 800, 1, 1);
    let b = solve(&p, eda(&p), 800, 1, 1);
    let c = solve(&p, eda(&p), 800, 1, 3);
    assert_eq!(a.evaluations, 1 + 800);
    assert_eq!(bits(&a), bits(&b), "run twice");
    assert_eq!(bits(&a), bits(&c), "1 thread vs 3");
    let d = solve(&p, eda(&p), 800, 2, 1);
    assert_ne!(bits(&a).1, bits(&d).1, "seed 2 gave seed 1's history");
}

#[test]
fn eda_refuses_bad_starts_naming_what_is_wrong() {
    let s = GaussianEdaSettings::new(P);
    let e = GaussianEda::new(s, &[0.0; 3], &[1.0; 2], &[-1.0; 3], &[1.0; 3]).unwrap_err();
    assert!(e.to_string().contains("equal, non-zero length"), "{e}");
    let e = GaussianEda::new(s, &[0.0; 3], &[1.0, 0.0, 1.0], &[-1.0; 3], &[1.0; 3]).unwrap_err();
    assert!(e.to_string().contains("sigma[1] = 0"), "{e}");
    let e = GaussianEda::new(s, &[0.0, 2.0, 0.0], &[1.0; 3], &[-1.0; 3], &[1.0; 3]).unwrap_err();
    assert!(
        e.to_string().contains("mean[1] = 2 is outside [-1, 1]"),
        "{e}"
    );
    let bad = GaussianEdaSettings {
        selected: P / 2,
        ..s
    };
    let e = GaussianEda::new(bad, &[0.0; 3], &[1.0; 3], &[-1.0; 3], &[1.0; 3]).unwrap_err();
    assert!(e.to_string().starts_with("eda.selected = 10"), "{e}");
}

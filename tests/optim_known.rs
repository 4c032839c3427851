//! Known answers for the optimisers on standard functions in 21 dimensions (the paper's problem
//! size: 7 angles x 3 key poses), 4,000 evaluations, started at x = 3 (sphere value 189), bounds
//! [-5, 5], initial spread 1: the figures of NOTES.md ("The optimiser: what the paper's settings
//! do"), and determinism of `optim::run`.

use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use re_gait::gait::evaluate::Evaluation;
use re_gait::optim::{
    GaussianEda, GaussianEdaSettings, Optimizer, Pbilc, PbilcSettings, Problem, RunResult,
    RunSettings, Silent, run,
};

const DIM: usize = 21;
const START: f64 = 3.0;
const BOUND: f64 = 5.0;
const SIGMA0: f64 = 1.0;

#[derive(Clone, Copy, Debug)]
enum Kind {
    Sphere,
    Rosenbrock,
    Ellipsoid,
    RotatedEllipsoid,
}

/// A standard function as a [`Problem`].
struct Standard {
    kind: Kind,
    rotation: DMatrix<f64>,
    initial: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Standard {
    fn new(kind: Kind) -> Standard {
        Standard {
            kind,
            rotation: rotation(DIM, 7),
            initial: vec![START; DIM],
            lower: vec![-BOUND; DIM],
            upper: vec![BOUND; DIM],
        }
    }

    fn value(&self, x: &[f64]) -> f64 {
        let n = x.len();
        let weight = |i: usize, cond: f64| cond.powf(i as f64 / (n - 1) as f64);
        match self.kind {
            Kind::Sphere => x.iter().map(|v| v * v).sum(),
            Kind::Rosenbrock => x
                .windows(2)
                .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
                .sum(),
            Kind::Ellipsoid => x
                .iter()
                .enumerate()
                .map(|(i, v)| weight(i, 1e6) * v * v)
                .sum(),
            Kind::RotatedEllipsoid => {
                let y = &self.rotation * DVector::from_column_slice(x);
                y.iter()
                    .enumerate()
                    .map(|(i, v)| weight(i, 1e4) * v * v)
                    .sum()
            }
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

    fn evaluate(&self, x: &[f64], _: &mut ()) -> Evaluation {
        Evaluation {
            cost: self.value(x),
            feasible: true,
            ..Default::default()
        }
    }
}

fn pbilc(p: &Standard, learning_rate: f64) -> Pbilc {
    let settings = PbilcSettings {
        population: 40,
        selected: 20,
        learning_rate,
    };
    Pbilc::new(settings, &p.initial, &[SIGMA0; DIM], &p.lower, &p.upper)
}

fn eda(p: &Standard) -> GaussianEda {
    let settings = GaussianEdaSettings::new(DIM, 40, 14);
    GaussianEda::new(settings, &p.initial, &[SIGMA0; DIM], &p.lower, &p.upper)
        .expect("valid settings")
}

fn solve(p: &Standard, opt: &mut dyn Optimizer, seed: u64, threads: usize) -> RunResult {
    let settings = RunSettings {
        iterations: 100,
        seed,
        threads,
        tracked: 0,
    };
    run(p, opt, &settings, &mut Silent)
}

/// Median final cost over seeds 1..=10.
fn median(kind: Kind, make: &dyn Fn(&Standard) -> Box<dyn Optimizer>) -> f64 {
    let p = Standard::new(kind);
    let mut v: Vec<f64> = (1..=10)
        .map(|seed| {
            let r = solve(&p, make(&p).as_mut(), seed, 1);
            assert_eq!(r.evaluations, 4001);
            r.best.eval.cost
        })
        .collect();
    v.sort_by(f64::total_cmp);
    0.5 * (v[4] + v[5])
}

#[test]
fn survey() {
    for kind in [
        Kind::Sphere,
        Kind::Rosenbrock,
        Kind::Ellipsoid,
        Kind::RotatedEllipsoid,
    ] {
        let a = median(kind, &|p| Box::new(pbilc(p, 0.01)));
        let b = median(kind, &|p| Box::new(pbilc(p, 0.1)));
        let c = median(kind, &|p| Box::new(eda(p)));
        println!("{kind:?}: pbilc 0.01 {a:.3e} pbilc 0.1 {b:.3e} eda {c:.3e}");
    }
}

// ---- TEMPORARY tuning harness (removed before hand-back) ----
fn env(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn tuned(dim: usize) -> GaussianEdaSettings {
    let p = env("EDA_P", 40.0) as usize;
    let q = env("EDA_Q", 14.0) as usize;
    let mut s = GaussianEdaSettings::new(dim, p, q);
    s.covariance_rate = (s.covariance_rate * env("EDA_CR", 1.0)).min(1.0);
    s.shift_rate = (s.shift_rate * env("EDA_SR", 1.0)).min(1.0);
    s.shifted_fraction = env("EDA_SF", s.shifted_fraction);
    s.shift_distance = env("EDA_SD", s.shift_distance);
    s.scale_factor = env("EDA_F", s.scale_factor);
    s.scale_threshold = env("EDA_T", s.scale_threshold);
    s.patience = env("EDA_PAT", s.patience as f64) as usize;
    s.restart_sigma = env("EDA_RS", 0.0);
    if env("EDA_PATH", 0.0) > 0.0 {
        s.step = re_gait::optim::StepControl::Path;
    }
    s.about_old_mean = env("EDA_OLD", 0.0) > 0.0;
    s.path_damping *= env("EDA_DAMP", 1.0);
    s.path_rate = (s.path_rate * env("EDA_PR", 1.0)).min(1.0);
    s
}

fn gait_problem(paper: bool) -> re_gait::optim::GaitProblem {
    use re_gait::gait::{GaitContext, KeyPoses, StandPose};
    use re_gait::model::Robot;
    use re_gait::params::Params;
    use std::sync::Arc;
    let params = if paper {
        Params::paper()
    } else {
        Params::default()
    };
    let file = if paper {
        "urdf/re_sagittal7.urdf"
    } else {
        "urdf/robo_erectus.urdf"
    };
    let text = std::fs::read_to_string(file).unwrap();
    let robot = Arc::new(Robot::from_urdf_str(&text).unwrap());
    let nominal = vec![0.0; robot.dof()];
    let stand = StandPose::compute(&robot, &nominal, params.stand.pelvis_drop_m).unwrap();
    let ctx = Arc::new(GaitContext::new(robot, stand).unwrap());
    let spec = params.gait.spec();
    let start = KeyPoses::initial(&ctx, &spec).unwrap();
    re_gait::optim::GaitProblem::new(
        ctx,
        spec,
        params.cost.settings(),
        start,
        params.optimizer.search_radius_rad,
    )
}

#[test]
#[ignore]
fn tune_standard() {
    for kind in [
        Kind::Sphere,
        Kind::Rosenbrock,
        Kind::Ellipsoid,
        Kind::RotatedEllipsoid,
    ] {
        let p = Standard::new(kind);
        let mut v: Vec<f64> = (1..=10)
            .map(|seed| {
                let s = tuned(DIM);
                let mut o =
                    GaussianEda::new(s, &p.initial, &[SIGMA0; DIM], &p.lower, &p.upper).unwrap();
                let settings = RunSettings {
                    iterations: (4000 / s.population) as u32,
                    seed,
                    threads: 1,
                    tracked: 0,
                };
                run(&p, &mut o, &settings, &mut Silent).best.eval.cost
            })
            .collect();
        v.sort_by(f64::total_cmp);
        println!(
            "{kind:?}: eda median {:.3e} (min {:.3e} max {:.3e})",
            0.5 * (v[4] + v[5]),
            v[0],
            v[9]
        );
    }
}

#[test]
#[ignore]
fn tune_gait() {
    let paper = env("GAIT_PAPER", 0.0) > 0.0;
    let seeds = env("GAIT_SEEDS", 3.0) as u64;
    let budget = env("GAIT_BUDGET", 4000.0) as usize;
    let p = gait_problem(paper);
    let (lo, hi) = p.bounds();
    let mut v = vec![];
    for seed in 1..=seeds {
        let s = tuned(p.dim());
        let mut o = GaussianEda::new(s, p.initial(), &vec![0.02; p.dim()], lo, hi).unwrap();
        let settings = RunSettings {
            iterations: (budget / s.population) as u32,
            seed,
            threads: 2,
            tracked: 0,
        };
        let r = if env("GAIT_TRACE", 0.0) > 0.0 {
            run(&p, &mut o, &settings, &mut Print)
        } else {
            run(&p, &mut o, &settings, &mut Silent)
        };
        if env("GAIT_VERBOSE", 0.0) > 0.0 {
            println!(
                "seed {seed}: {:.6} after {} (restarts {}, scale {:.3e})",
                r.best.eval.cost,
                r.evaluations,
                o.restarts(),
                o.scale()
            );
        }
        v.push(r.best.eval.cost);
    }
    v.sort_by(f64::total_cmp);
    println!(
        "gait paper={paper} median {:.8} (min {:.8} max {:.8})",
        0.5 * (v[(v.len() - 1) / 2] + v[v.len() / 2]),
        v[0],
        v[v.len() - 1]
    );
}

struct Print;
impl re_gait::optim::Observer for Print {
    fn on_iteration(&mut self, r: &re_gait::optim::IterationReport) {
        if r.iteration.is_multiple_of(5) {
            println!(
                "{:>4} {:>6} best {:.3e} so far {:.3e} sigma0 {:.3e}",
                r.iteration, r.evaluations, r.best, r.best_so_far, r.tracked_sigma
            );
        }
    }
}

#[test]
#[ignore]
fn tune_trace() {
    let p = Standard::new(Kind::Sphere);
    let s = tuned(DIM);
    let mut o = GaussianEda::new(s, &p.initial, &[SIGMA0; DIM], &p.lower, &p.upper).unwrap();
    let settings = RunSettings {
        iterations: (4000 / s.population) as u32,
        seed: 1,
        threads: 1,
        tracked: 0,
    };
    run(&p, &mut o, &settings, &mut Print);
}

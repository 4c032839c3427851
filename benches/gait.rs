//! Criterion benches of the gait cost and the optimiser on the 23-DOF Robo-Erectus, with the
//! default parameters:
//!
//! - `gait/cost_evaluation_cycle`: one evaluation of the start guess: key poses repaired by IK,
//!   the splines built, and the cost and constraints over one cycle at 100 samples per step (200
//!   dense samples: sampling with IK, base motion, two Newton-Euler passes, ZMP, support polygon).
//!   The guess breaks the torque bound, so the walk's transitions are not checked.
//! - `gait/cost_evaluation_feasible`: one evaluation of a feasible candidate (the best of a
//!   20-iteration default run): the cycle as above, then the walk's start and stop transitions
//!   sampled every 20 ms as constraints (the motion built, about 170 more samples).
//! - `gait/eda_generation`: one generation of the default optimiser (P = 20): sampling, 20
//!   evaluations on 2 threads, the model update.
//!
//! The wall time of a whole default optimisation is in the README (`re-gait optimize`).

use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand::rngs::StdRng;
use re_gait::app::GaitProblem;
use re_gait::app::params::Params;
use re_gait::app::pipeline::{problem_for, run_eda};
use re_gait::optim::{Candidate, GaussianEda, Optimizer, Problem, Silent, evaluate_all};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

fn problem() -> GaitProblem {
    let params = Params::default();
    let params = Params {
        urdf: Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("urdf/robo_erectus.urdf")
            .display()
            .to_string(),
        ..params
    };
    problem_for(&params, None).expect("problem")
}

fn benches(c: &mut Criterion) {
    let p = problem();
    let params = Params::default();
    let mut g = c.benchmark_group("gait");
    g.sample_size(20).measurement_time(Duration::from_secs(8));
    let x = p.initial().to_vec();
    let mut scratch = p.scratch();
    g.bench_function("cost_evaluation_cycle", |b| {
        b.iter(|| black_box(p.evaluate(black_box(&x), &mut scratch)))
    });
    let mut short = params.optimizer;
    short.iterations = 20;
    let best = run_eda(&short, &p, 1, &mut Silent).expect("eda").best;
    assert!(
        best.eval.feasible,
        "a 20-iteration run finds a feasible gait"
    );
    g.bench_function("cost_evaluation_feasible", |b| {
        b.iter(|| black_box(p.evaluate(black_box(&best.x), &mut scratch)))
    });
    let (lo, hi) = p.bounds();
    let sigma = vec![params.optimizer.initial_sigma_rad; p.dim()];
    let mut opt =
        GaussianEda::new(params.optimizer.eda(), p.initial(), &sigma, lo, hi).expect("eda");
    let mut rng = StdRng::seed_from_u64(1);
    g.bench_function("eda_generation", |b| {
        b.iter(|| {
            let xs = opt.ask(&mut rng);
            let pop = evaluate_all(&p, xs, params.optimizer.threads as usize);
            opt.tell(&pop.iter().map(Candidate::scored).collect::<Vec<_>>());
            black_box(pop.len())
        })
    });
    g.finish();
}

criterion_group!(gait, benches);
criterion_main!(gait);

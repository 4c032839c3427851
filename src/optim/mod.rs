//! Optimisation, with the problem and the solver kept apart: a [`Problem`] scores candidate
//! vectors; an [`Optimizer`] proposes a population ([`Optimizer::ask`]) and updates its model
//! from the scored population ([`Optimizer::tell`]); [`run`] drives them for a number of
//! iterations with a seeded RNG, evaluating each population on worker threads, and reports every
//! iteration to an [`Observer`].

pub mod eda;
pub mod pbilc;
pub mod problem;

pub use eda::{EdaError, GaussianEda, GaussianEdaSettings};
pub use pbilc::{Pbilc, PbilcSettings};
pub use problem::GaitProblem;

use crate::gait::evaluate::Evaluation;
use rand::SeedableRng;
use rand::rngs::StdRng;

/// Something that scores candidate vectors.
pub trait Problem: Sync {
    /// Per-thread buffers.
    type Scratch: Send;
    /// Number of variables.
    fn dim(&self) -> usize;
    /// Lower and upper bounds of each variable.
    fn bounds(&self) -> (&[f64], &[f64]);
    /// The starting point.
    fn initial(&self) -> &[f64];
    /// Fresh buffers.
    fn scratch(&self) -> Self::Scratch;
    /// Score one candidate.
    fn evaluate(&self, x: &[f64], scratch: &mut Self::Scratch) -> Evaluation;
}

/// A candidate and its score.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// The variables.
    pub x: Vec<f64>,
    /// Its evaluation.
    pub eval: Evaluation,
}

/// A population-based optimiser that keeps a probability model.
pub trait Optimizer {
    /// Name for reports.
    fn name(&self) -> &'static str;
    /// Sample the next population.
    fn ask(&mut self, rng: &mut StdRng) -> Vec<Vec<f64>>;
    /// Update the model from the scored population.
    fn tell(&mut self, population: &[Candidate]);
    /// The model's per-variable mean and standard deviation.
    fn model(&self) -> (Vec<f64>, Vec<f64>);
}

/// One iteration's summary.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IterationReport {
    /// Iteration number, from 1.
    pub iteration: u32,
    /// Cost evaluations so far.
    pub evaluations: u32,
    /// Best cost in this population.
    pub best: f64,
    /// Mean cost of this population.
    pub mean: f64,
    /// Best cost so far.
    pub best_so_far: f64,
    /// Whether the best so far is feasible.
    pub feasible: bool,
    /// The model mean of the tracked variable (paper Fig. 4).
    pub tracked_mean: f64,
    /// The model spread of the tracked variable.
    pub tracked_sigma: f64,
}

/// Receives progress.
pub trait Observer {
    /// Called after every iteration.
    fn on_iteration(&mut self, report: &IterationReport);
}

/// An observer that does nothing.
pub struct Silent;

impl Observer for Silent {
    fn on_iteration(&mut self, _: &IterationReport) {}
}

/// How a run goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSettings {
    /// Iterations (generations).
    pub iterations: u32,
    /// RNG seed.
    pub seed: u64,
    /// Worker threads for evaluation (1: the calling thread only).
    pub threads: usize,
    /// Which variable's model to track in the history.
    pub tracked: usize,
}

/// The outcome of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// The best candidate found (the initial point when nothing beat it).
    pub best: Candidate,
    /// Every iteration's summary.
    pub history: Vec<IterationReport>,
    /// Cost evaluations used.
    pub evaluations: u32,
}

/// Evaluate `xs` on up to `threads` threads, in order.
pub fn evaluate_all<P: Problem>(problem: &P, xs: Vec<Vec<f64>>, threads: usize) -> Vec<Candidate> {
    let threads = threads.max(1).min(xs.len().max(1));
    if threads == 1 {
        let mut s = problem.scratch();
        return xs
            .into_iter()
            .map(|x| {
                let eval = problem.evaluate(&x, &mut s);
                Candidate { x, eval }
            })
            .collect();
    }
    let chunk = xs.len().div_ceil(threads);
    let mut out: Vec<Candidate> = Vec::with_capacity(xs.len());
    std::thread::scope(|scope| {
        let handles: Vec<_> = xs
            .chunks(chunk)
            .map(|part| {
                scope.spawn(move || {
                    let mut s = problem.scratch();
                    part.iter()
                        .map(|x| Candidate {
                            x: x.clone(),
                            eval: problem.evaluate(x, &mut s),
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            match h.join() {
                Ok(v) => out.extend(v),
                Err(e) => std::panic::resume_unwind(e),
            }
        }
    });
    out
}

/// The optimiser `params` choose (`optimizer.algorithm`), started at the problem's initial point
/// with spread `initial_sigma_rad`, run with `seed` (not 0): what `re-gait optimize` and the node
/// run.
pub fn run_configured<P: Problem>(
    params: &crate::params::OptimizerParams,
    problem: &P,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<RunResult, EdaError> {
    match params.algorithm {
        crate::params::Algorithm::Pbilc => Ok(run_pbilc(params, problem, seed, observer)),
        crate::params::Algorithm::Eda => run_eda(params, problem, seed, observer),
    }
}

/// The run settings `params` give.
fn run_settings(params: &crate::params::OptimizerParams, seed: u64) -> RunSettings {
    RunSettings {
        iterations: params.iterations,
        seed,
        threads: params.threads as usize,
        tracked: 0,
    }
}

/// PBILc as `params` configure it (initial spread `initial_sigma_rad` around the problem's start),
/// run with `seed` (not 0). The paper's optimiser.
pub fn run_pbilc<P: Problem>(
    params: &crate::params::OptimizerParams,
    problem: &P,
    seed: u64,
    observer: &mut dyn Observer,
) -> RunResult {
    let (lo, hi) = problem.bounds();
    let sigma = vec![params.initial_sigma_rad; problem.dim()];
    let mut opt = Pbilc::new(params.pbilc(), problem.initial(), &sigma, lo, hi);
    run(problem, &mut opt, &run_settings(params, seed), observer)
}

/// The eda as `params` configure it, like [`run_pbilc`]. The default optimiser.
pub fn run_eda<P: Problem>(
    params: &crate::params::OptimizerParams,
    problem: &P,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<RunResult, EdaError> {
    let (lo, hi) = problem.bounds();
    let sigma = vec![params.initial_sigma_rad; problem.dim()];
    let mut opt = GaussianEda::new(params.eda(), problem.initial(), &sigma, lo, hi)?;
    Ok(run(
        problem,
        &mut opt,
        &run_settings(params, seed),
        observer,
    ))
}

/// Run `optimizer` on `problem`. Deterministic for a given seed, whatever the thread count.
pub fn run<P: Problem, O: Optimizer + ?Sized>(
    problem: &P,
    optimizer: &mut O,
    settings: &RunSettings,
    observer: &mut dyn Observer,
) -> RunResult {
    let mut rng = StdRng::seed_from_u64(settings.seed);
    let mut best = evaluate_all(problem, vec![problem.initial().to_vec()], 1)
        .pop()
        .expect("one candidate in, one out");
    let mut evaluations = 1;
    let mut history = Vec::with_capacity(settings.iterations as usize);
    for it in 1..=settings.iterations {
        let xs = optimizer.ask(&mut rng);
        let pop = evaluate_all(problem, xs, settings.threads);
        evaluations += pop.len() as u32;
        let costs: Vec<f64> = pop.iter().map(|c| c.eval.cost).collect();
        let gen_best = pop
            .iter()
            .min_by(|a, b| a.eval.cost.total_cmp(&b.eval.cost))
            .cloned();
        if let Some(g) = &gen_best
            && g.eval.cost < best.eval.cost
        {
            best = g.clone();
        }
        optimizer.tell(&pop);
        let (mean, sigma) = optimizer.model();
        let k = settings.tracked.min(mean.len().saturating_sub(1));
        let report = IterationReport {
            iteration: it,
            evaluations,
            best: gen_best.map_or(f64::NAN, |g| g.eval.cost),
            mean: costs.iter().sum::<f64>() / costs.len().max(1) as f64,
            best_so_far: best.eval.cost,
            feasible: best.eval.feasible,
            tracked_mean: mean.get(k).copied().unwrap_or(f64::NAN),
            tracked_sigma: sigma.get(k).copied().unwrap_or(f64::NAN),
        };
        observer.on_iteration(&report);
        history.push(report);
    }
    RunResult {
        best,
        history,
        evaluations,
    }
}

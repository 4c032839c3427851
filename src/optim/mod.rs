//! Optimisation, with the problem and the solver kept apart: a [`Problem`] scores candidate
//! vectors; an [`Optimizer`] proposes a population ([`Optimizer::ask`]) and updates its model
//! from the scored population ([`Optimizer::tell`]); [`run`] drives them for a number of
//! iterations with a seeded RNG, evaluating each population on worker threads, and reports every
//! iteration to an [`Observer`].

//!
//! This module depends on nothing else in the crate: a problem's evaluation is its own type, and
//! the optimisers see only its [`Score`] (cost and feasibility).

pub mod eda;
pub mod pbilc;

pub use eda::{EdaError, GaussianEda, GaussianEdaSettings};
pub use pbilc::{Pbilc, PbilcSettings};

use rand::SeedableRng;
use rand::rngs::StdRng;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};

/// What an optimiser needs of an evaluation: lower cost is better; feasible means every
/// constraint is met.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Score {
    /// The cost to minimise (penalties included).
    pub cost: f64,
    /// Whether every constraint is met.
    pub feasible: bool,
}

/// An evaluation that can be ranked.
pub trait Scored {
    /// Its cost and feasibility.
    fn score(&self) -> Score;
}

impl Scored for Score {
    fn score(&self) -> Score {
        *self
    }
}

/// Something that scores candidate vectors.
pub trait Problem: Sync {
    /// Per-thread buffers.
    type Scratch: Send;
    /// One candidate's evaluation (whatever the problem reports beyond its score).
    type Eval: Scored + Clone + Send;
    /// Number of variables.
    fn dim(&self) -> usize;
    /// Lower and upper bounds of each variable.
    fn bounds(&self) -> (&[f64], &[f64]);
    /// The starting point.
    fn initial(&self) -> &[f64];
    /// Fresh buffers.
    fn scratch(&self) -> Self::Scratch;
    /// Score one candidate completely.
    fn evaluate(&self, x: &[f64], scratch: &mut Self::Scratch) -> Self::Eval;
    /// The first part of [`Problem::evaluate`], which [`Problem::confirm`] completes, for a
    /// problem whose evaluation ends with a costlier check that [`run`] needs only for some
    /// candidates (see there). By default the whole evaluation.
    fn screen(&self, x: &[f64], scratch: &mut Self::Scratch) -> Self::Eval {
        self.evaluate(x, scratch)
    }
    /// The rest of the evaluation of `x` after [`Problem::screen`] gave `eval`:
    /// `confirm(x, screen(x))` equals `evaluate(x)`. By default nothing is left.
    fn confirm(&self, x: &[f64], eval: Self::Eval, scratch: &mut Self::Scratch) -> Self::Eval {
        let _ = (x, scratch);
        eval
    }
}

/// A candidate and its evaluation (for the optimisers: its [`Score`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate<E = Score> {
    /// The variables.
    pub x: Vec<f64>,
    /// Its evaluation.
    pub eval: E,
}

impl<E: Scored> Candidate<E> {
    /// The candidate as the optimisers see it: its variables and its score.
    pub fn scored(&self) -> Candidate {
        Candidate {
            x: self.x.clone(),
            eval: self.eval.score(),
        }
    }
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
    /// The candidates of a scored population (indices) whose evaluations must be complete
    /// before [`Optimizer::tell`]: those it selects to learn from. None (the default): every
    /// candidate.
    fn selected(&self, population: &[Candidate]) -> Option<Vec<usize>> {
        let _ = population;
        None
    }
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
    /// Called once before the first iteration with the number of iterations planned (a stop
    /// may end the run sooner).
    fn on_start(&mut self, planned_iterations: u32) {
        let _ = planned_iterations;
    }
    /// Called after every iteration.
    fn on_iteration(&mut self, report: &IterationReport);
    /// Whether the run should end now, after the iteration just reported (a budget, a cancel);
    /// the result is then the best so far. Asked after every [`Observer::on_iteration`].
    fn should_stop(&mut self) -> bool {
        false
    }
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
pub struct RunResult<E = Score> {
    /// The best candidate found (the initial point when nothing beat it).
    pub best: Candidate<E>,
    /// Every iteration's summary.
    pub history: Vec<IterationReport>,
    /// Cost evaluations used.
    pub evaluations: u32,
}

/// `f(item, scratch)` for each of `items` on up to `threads` threads (this one and `threads - 1`
/// spawned, each with its own scratch, each taking the next item not yet taken, so that a thread
/// whose items were quick takes more), the results in order.
fn map_parallel<P: Problem, T: Send, R: Send>(
    problem: &P,
    items: Vec<T>,
    threads: usize,
    f: impl Fn(T, &mut P::Scratch) -> R + Sync,
) -> Vec<R> {
    let threads = threads.max(1).min(items.len().max(1));
    if threads == 1 {
        let mut s = problem.scratch();
        return items.into_iter().map(|x| f(x, &mut s)).collect();
    }
    let slots: Vec<Mutex<Option<T>>> = items.into_iter().map(|x| Mutex::new(Some(x))).collect();
    let results: Vec<Mutex<Option<R>>> = slots.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let work = || {
        let mut s = problem.scratch();
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            let Some(slot) = slots.get(i) else { break };
            let item = slot.lock().unwrap_or_else(PoisonError::into_inner).take();
            if let Some(x) = item {
                let r = f(x, &mut s);
                *results[i].lock().unwrap_or_else(PoisonError::into_inner) = Some(r);
            }
        }
    };
    std::thread::scope(|scope| {
        let handles: Vec<_> = (1..threads).map(|_| scope.spawn(work)).collect();
        work();
        for h in handles {
            if let Err(e) = h.join() {
                std::panic::resume_unwind(e);
            }
        }
    });
    results
        .into_iter()
        .map(|r| {
            r.into_inner()
                .unwrap_or_else(PoisonError::into_inner)
                .expect("every item is mapped once")
        })
        .collect()
}

/// Evaluate `xs` completely on up to `threads` threads, in order.
pub fn evaluate_all<P: Problem>(
    problem: &P,
    xs: Vec<Vec<f64>>,
    threads: usize,
) -> Vec<Candidate<P::Eval>> {
    let evals = map_parallel(problem, xs.iter().collect(), threads, |x, s| {
        problem.evaluate(x, s)
    });
    xs.into_iter()
        .zip(evals)
        .map(|(x, eval)| Candidate { x, eval })
        .collect()
}

/// The index of the lowest cost (the first of equals).
fn lowest(population: &[Candidate]) -> Option<usize> {
    (0..population.len())
        .min_by(|&a, &b| population[a].eval.cost.total_cmp(&population[b].eval.cost))
}

/// Evaluate a population with the costlier part of the evaluation only where it matters:
/// every candidate is screened ([`Problem::screen`]); then, in rounds, the candidates the
/// optimiser would select from the scores so far ([`Optimizer::selected`]) and the
/// population's best are confirmed ([`Problem::confirm`]) if they are not yet, until a round
/// finds them all confirmed. A confirmation can only raise a cost (a refused candidate takes its
/// penalty and drops out of the selection), so the rounds end, at the latest when every
/// candidate is confirmed. The others keep their screened evaluation. The result depends only
/// on the candidates, not on the thread count.
pub fn evaluate_selected<P: Problem, O: Optimizer + ?Sized>(
    problem: &P,
    optimizer: &O,
    xs: Vec<Vec<f64>>,
    threads: usize,
) -> Vec<Candidate<P::Eval>> {
    let evals = map_parallel(problem, xs.iter().collect(), threads, |x, s| {
        problem.screen(x, s)
    });
    let mut pop: Vec<Candidate<P::Eval>> = xs
        .into_iter()
        .zip(evals)
        .map(|(x, eval)| Candidate { x, eval })
        .collect();
    let mut confirmed = vec![false; pop.len()];
    loop {
        let scored: Vec<Candidate> = pop.iter().map(Candidate::scored).collect();
        let mut need = optimizer
            .selected(&scored)
            .unwrap_or_else(|| (0..pop.len()).collect());
        need.extend(lowest(&scored));
        need.sort_unstable();
        need.dedup();
        need.retain(|&i| i < pop.len() && !confirmed[i]);
        if need.is_empty() {
            return pop;
        }
        let jobs: Vec<(&[f64], P::Eval)> = need
            .iter()
            .map(|&i| (pop[i].x.as_slice(), pop[i].eval.clone()))
            .collect();
        let done = map_parallel(problem, jobs, threads, |(x, e), s| problem.confirm(x, e, s));
        for (&i, eval) in need.iter().zip(done) {
            pop[i].eval = eval;
            confirmed[i] = true;
        }
    }
}

/// Run `optimizer` on `problem`. Deterministic for a given seed, whatever the thread count.
/// The starting point is evaluated completely; each population through [`evaluate_selected`],
/// so the best of every population (and so the best so far) has a complete evaluation.
pub fn run<P: Problem, O: Optimizer + ?Sized>(
    problem: &P,
    optimizer: &mut O,
    settings: &RunSettings,
    observer: &mut dyn Observer,
) -> RunResult<P::Eval> {
    let mut rng = StdRng::seed_from_u64(settings.seed);
    let mut best = evaluate_all(problem, vec![problem.initial().to_vec()], 1)
        .pop()
        .expect("one candidate in, one out");
    let mut evaluations = 1;
    let mut history = Vec::with_capacity(settings.iterations as usize);
    observer.on_start(settings.iterations);
    for it in 1..=settings.iterations {
        let xs = optimizer.ask(&mut rng);
        let pop = evaluate_selected(problem, &*optimizer, xs, settings.threads);
        evaluations += pop.len() as u32;
        let scored: Vec<Candidate> = pop.iter().map(Candidate::scored).collect();
        let costs: Vec<f64> = scored.iter().map(|c| c.eval.cost).collect();
        let gen_best = pop
            .iter()
            .min_by(|a, b| a.eval.score().cost.total_cmp(&b.eval.score().cost))
            .cloned();
        if let Some(g) = &gen_best
            && g.eval.score().cost < best.eval.score().cost
        {
            best = g.clone();
        }
        optimizer.tell(&scored);
        let (mean, sigma) = optimizer.model();
        let k = settings.tracked.min(mean.len().saturating_sub(1));
        let report = IterationReport {
            iteration: it,
            evaluations,
            best: gen_best.map_or(f64::NAN, |g| g.eval.score().cost),
            mean: costs.iter().sum::<f64>() / costs.len().max(1) as f64,
            best_so_far: best.eval.score().cost,
            feasible: best.eval.score().feasible,
            tracked_mean: mean.get(k).copied().unwrap_or(f64::NAN),
            tracked_sigma: sigma.get(k).copied().unwrap_or(f64::NAN),
        };
        observer.on_iteration(&report);
        history.push(report);
        if observer.should_stop() {
            break;
        }
    }
    RunResult {
        best,
        history,
        evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A candidate's score and whether its costly part ran.
    #[derive(Clone, Debug, PartialEq)]
    struct Checked {
        score: Score,
        confirmed: bool,
    }

    impl Scored for Checked {
        fn score(&self) -> Score {
            self.score
        }
    }

    /// The sphere around (0.3, 0.3); the costly part refuses every candidate with x0 > 0.35.
    struct Refusing;

    impl Problem for Refusing {
        type Scratch = ();
        type Eval = Checked;
        fn dim(&self) -> usize {
            2
        }
        fn bounds(&self) -> (&[f64], &[f64]) {
            (&[-1.0, -1.0], &[1.0, 1.0])
        }
        fn initial(&self) -> &[f64] {
            &[0.0, 0.0]
        }
        fn scratch(&self) {}
        fn evaluate(&self, x: &[f64], s: &mut ()) -> Checked {
            let e = self.screen(x, s);
            self.confirm(x, e, s)
        }
        fn screen(&self, x: &[f64], _: &mut ()) -> Checked {
            let cost = (x[0] - 0.3).powi(2) + (x[1] - 0.3).powi(2);
            Checked {
                score: Score {
                    cost,
                    feasible: true,
                },
                confirmed: false,
            }
        }
        fn confirm(&self, x: &[f64], mut e: Checked, _: &mut ()) -> Checked {
            e.confirmed = true;
            if x[0] > 0.35 {
                e.score.cost += 1000.0;
                e.score.feasible = false;
            }
            e
        }
    }

    fn eda() -> GaussianEda {
        GaussianEda::new(
            GaussianEdaSettings::new(20),
            &[0.0, 0.0],
            &[0.3, 0.3],
            &[-1.0, -1.0],
            &[1.0, 1.0],
        )
        .expect("eda")
    }

    /// `map_parallel` gives the results in the items' order on any number of threads, also when the
    /// threads take the items unevenly.
    #[test]
    fn the_results_keep_the_items_order_whichever_thread_maps_them() {
        // Every fifth item is slow, so the threads take the items unevenly.
        let expected: Vec<usize> = (0..37).map(|i| i * i).collect();
        for threads in 1..=4 {
            let out = map_parallel(&Refusing, (0..37).collect(), threads, |i: usize, _| {
                if i.is_multiple_of(5) {
                    std::thread::sleep(std::time::Duration::from_millis(2));
                }
                i * i
            });
            assert_eq!(out, expected, "{threads} threads");
        }
        assert!(map_parallel(&Refusing, Vec::<usize>::new(), 2, |i, _| i).is_empty());
    }

    /// The rule of `evaluate_selected`: after it, the candidates the EDA selects (from the final
    /// scores) and the population's best are all confirmed, some others are not, and the result
    /// is the same on 1 and 2 threads. PBILc, which selects none, gets its best confirmed and
    /// nothing else; an optimiser without a selection rule gets every candidate confirmed.
    #[test]
    fn the_selected_candidates_and_the_best_are_confirmed_and_only_they() {
        let mut opt = eda();
        let mut rng = StdRng::seed_from_u64(5);
        let mut skipped = 0;
        for _ in 0..30 {
            let xs = opt.ask(&mut rng);
            let pop = evaluate_selected(&Refusing, &opt, xs.clone(), 1);
            assert_eq!(pop, evaluate_selected(&Refusing, &opt, xs, 2));
            let scored: Vec<Candidate> = pop.iter().map(Candidate::scored).collect();
            let selected = opt.selected(&scored).expect("the EDA selects");
            assert_eq!(selected.len(), opt.settings().selected);
            for i in selected.iter().copied().chain(lowest(&scored)) {
                assert!(pop[i].eval.confirmed, "candidate {i} used unconfirmed");
            }
            skipped += pop.iter().filter(|c| !c.eval.confirmed).count();
            opt.tell(&scored);
        }
        assert!(
            skipped > 30 * 10,
            "only {skipped} of 600 candidates skipped the costly part"
        );

        let pbilc = Pbilc::new(
            PbilcSettings {
                population: 10,
                selected: 3,
                learning_rate: 0.1,
            },
            &[0.0, 0.0],
            &[0.3, 0.3],
            &[-1.0, -1.0],
            &[1.0, 1.0],
        );
        let xs = vec![
            vec![0.36, 0.3],
            vec![0.5, 0.1],
            vec![-0.2, 0.9],
            vec![0.3, 0.2],
        ];
        let pop = evaluate_selected(&Refusing, &pbilc, xs.clone(), 2);
        let confirmed: Vec<bool> = pop.iter().map(|c| c.eval.confirmed).collect();
        // The screened best (0.36, 0.3) is refused on confirmation; then (0.3, 0.2) is the best.
        assert_eq!(confirmed, [true, false, false, true]);
        assert!(!pop[0].eval.score.feasible && pop[3].eval.score.feasible);

        struct Everything;
        impl Optimizer for Everything {
            fn name(&self) -> &'static str {
                "everything"
            }
            fn ask(&mut self, _: &mut StdRng) -> Vec<Vec<f64>> {
                Vec::new()
            }
            fn tell(&mut self, _: &[Candidate]) {}
            fn model(&self) -> (Vec<f64>, Vec<f64>) {
                (Vec::new(), Vec::new())
            }
        }
        let pop = evaluate_selected(&Refusing, &Everything, xs, 2);
        assert!(pop.iter().all(|c| c.eval.confirmed));
    }

    /// A run's best is confirmed: a refused candidate never becomes the best so far.
    #[test]
    fn the_best_of_a_run_is_confirmed() {
        let settings = RunSettings {
            iterations: 40,
            seed: 3,
            threads: 2,
            tracked: 0,
        };
        let out = run(&Refusing, &mut eda(), &settings, &mut Silent);
        assert!(
            out.best.eval.confirmed && out.best.eval.score.feasible,
            "{:?}",
            out.best
        );
        assert!(out.best.x[0] <= 0.35);
    }
}

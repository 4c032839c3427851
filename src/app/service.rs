//! What the node's `/optimize_gait` does, without the node: it maps a request onto the parameters
//! (0 or false: keep the configured value), validates it, optimises, checks the result over a
//! whole walk (standing, start, steps, stop), and, with `apply`, hands back the plan to stream. An
//! infeasible gait is reported, never handed back. An observer given to
//! [`GaitService::optimise_observed`] sees every iteration and may end the run (the node's action
//! cancels this way): the answer is then the best so far, never handed back to apply, and the
//! service's warm start is left as it was. The work runs on a thread of its own at the
//! lowest priority (nice 19 by default, see [`GaitService::with_priority`]), with the
//! evaluation workers it starts, so that it only takes the CPU the stream leaves.

use super::params::{ParamError, Params};
use super::pipeline::optimize_within;
use super::problem::GaitProblem;
use crate::exec::{self, Priority};
use crate::gait::walker::check_walk_stops;
use crate::gait::{GaitContext, GaitPlan, GaitSpec, KeyPoses};
use crate::msgs::{OptimizeGaitRequest, OptimizeGaitResponse};
use crate::optim::{Observer, Silent};
use std::sync::Arc;
use std::time::Duration;

/// Request field for each parameter the service can set, to name it in errors.
const FIELDS: [(&str, &str); 8] = [
    ("gait.step_length_m", "step_length"),
    ("gait.step_height_m", "step_height"),
    ("gait.step_period_s", "step_period"),
    ("cost.zmp_weight", "zmp_weight"),
    ("optimizer.population", "population"),
    ("optimizer.selected", "selected"),
    ("optimizer.learning_rate", "learning_rate"),
    ("optimizer.iterations", "iterations"),
];

/// The configured parameters with the request's non-zero fields put in, validated. Errors name
/// the request field and the bound. The request has no algorithm field: the configured
/// `optimizer.algorithm` runs (the eda by default). `population` and `selected` mean P and Q for
/// either (for the eda Q counts mirrored pairs, so also Q < P/2 and P even); `learning_rate` is
/// PBILc's alpha, validated for either but unused by the eda.
pub fn request_params(base: &Params, r: &OptimizeGaitRequest) -> Result<Params, String> {
    let mut p = base.clone();
    let set = |slot: &mut f64, v: f64| {
        if v != 0.0 {
            *slot = v;
        }
    };
    set(&mut p.gait.step_length_m, r.step_length);
    set(&mut p.gait.step_height_m, r.step_height);
    set(&mut p.gait.step_period_s, r.step_period);
    set(&mut p.cost.zmp_weight, r.zmp_weight);
    set(&mut p.optimizer.learning_rate, r.learning_rate);
    if r.population != 0 {
        p.optimizer.population = r.population;
    }
    if r.selected != 0 {
        p.optimizer.selected = r.selected;
    }
    if r.iterations != 0 {
        p.optimizer.iterations = r.iterations;
    }
    p.optimizer.seed = r.seed;
    p.validate().map_err(|e| rename(&e))?;
    Ok(p)
}

fn rename(e: &ParamError) -> String {
    let mut text = e.to_string();
    for (param, field) in FIELDS {
        if text.starts_with(param) {
            text = format!("{field} ({param}){}", &text[param.len()..]);
            break;
        }
    }
    text
}

/// The answer to one request, and with `apply` and a feasible result the plan to stream.
pub struct ServiceOutcome {
    /// The answer to send (the node may turn success into failure if applying fails).
    pub response: OptimizeGaitResponse,
    /// The gait to put on the stream; `None` without `apply` or when nothing fit to stream.
    pub apply: Option<Arc<GaitPlan>>,
    /// The observer ended the run (after the iteration it saw last): `response` holds the best so
    /// far, with `success` false, and there is nothing to apply.
    pub stopped: bool,
}

impl ServiceOutcome {
    fn answer(response: OptimizeGaitResponse) -> Self {
        ServiceOutcome {
            response,
            apply: None,
            stopped: false,
        }
    }
}

/// The name of the thread an optimisation runs on (its evaluation workers inherit it, as they
/// inherit its priority): at most 15 bytes, the kernel's limit.
pub const OPTIMISE_THREAD: &str = "re_gait search";

/// The priority an optimisation runs at unless [`GaitService::with_priority`] says otherwise.
/// Nice 19 rather than `SCHED_IDLE`: on the shared 2-core machine (benches/optimizer_priority.sh,
/// README "Benchmarks") the two left a subscriber the same longest gaps when it was quiet, but
/// under other programs' load `SCHED_IDLE` let the node's own stamps and the subscriber's arrivals
/// slip further (an idle thread, starved by that load, may hold a lock the other threads of the
/// process wait for; nice 19 still gets a small share and lets go sooner).
pub const DEFAULT_PRIORITY: Priority = Priority::Nice19;

/// The service's optimiser for one robot context: the configured parameters, the last feasible
/// optimum, which a request with the same step parameters starts from, and the priority its work
/// runs at.
pub struct GaitService {
    params: Params,
    ctx: Arc<GaitContext>,
    current: Option<(GaitSpec, KeyPoses)>,
    priority: Priority,
}

impl GaitService {
    /// The service for the walker's robot context `ctx`, configured by `params`.
    pub fn new(params: Params, ctx: Arc<GaitContext>) -> GaitService {
        GaitService {
            params,
            ctx,
            current: None,
            priority: DEFAULT_PRIORITY,
        }
    }

    /// The service with its work run at `priority` (default [`DEFAULT_PRIORITY`]).
    pub fn with_priority(self, priority: Priority) -> GaitService {
        GaitService { priority, ..self }
    }

    /// The priority an optimisation runs at.
    pub fn priority(&self) -> Priority {
        self.priority
    }

    /// The configured parameters (a request's zero fields keep these).
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Answer `r`, working on a thread [`OPTIMISE_THREAD`] at the service's priority (the caller
    /// waits, at its own).
    pub fn optimise(&mut self, r: &OptimizeGaitRequest) -> ServiceOutcome {
        self.optimise_observed(r, &mut Silent)
    }

    /// [`Self::optimise`], with every iteration reported to `observer`, which may end the run
    /// (see [`ServiceOutcome::stopped`]). It is called on the optimisation's thread.
    pub fn optimise_observed(
        &mut self,
        r: &OptimizeGaitRequest,
        observer: &mut (dyn Observer + Send),
    ) -> ServiceOutcome {
        let priority = self.priority;
        let run = || self.optimise_here(r, observer);
        exec::run_at(priority, OPTIMISE_THREAD, run).unwrap_or_else(|e| {
            ServiceOutcome::answer(OptimizeGaitResponse::refused(format!(
                "cannot start the optimiser's thread at {priority:?} priority: {e}"
            )))
        })
    }

    fn optimise_here(
        &mut self,
        r: &OptimizeGaitRequest,
        observer: &mut (dyn Observer + Send),
    ) -> ServiceOutcome {
        let p = match request_params(&self.params, r) {
            Ok(p) => p,
            Err(m) => return ServiceOutcome::answer(OptimizeGaitResponse::refused(m)),
        };
        let spec = p.gait;
        let start = match &self.current {
            Some((s, k)) if *s == spec => k.clone(),
            _ => match KeyPoses::initial(&self.ctx, &spec) {
                Ok(k) => k,
                Err(e) => {
                    return ServiceOutcome::answer(OptimizeGaitResponse::refused(format!(
                        "no starting gait for these step parameters: {e}"
                    )));
                }
            },
        };
        let problem = GaitProblem::new(
            self.ctx.clone(),
            spec,
            p.cost,
            start,
            p.optimizer.search_radius_rad,
        );
        let budget = Duration::from_secs_f64(p.node.optimize_timeout_s);
        let out = match optimize_within(&p, &problem, observer, Some(budget)) {
            Ok(o) => o,
            Err(e) => return ServiceOutcome::answer(OptimizeGaitResponse::refused(e.to_string())),
        };
        let plan = Arc::new(out.plan);
        let e = &out.file.evaluation;
        // A stopped run is never applied: its walk is not checked, so that the stop is quick.
        let walk = (!out.stopped).then(|| check_walk_stops(&plan, &p.cost));
        let feasible = e.feasible && walk.as_ref().is_none_or(|w| w.feasible);
        let budget_note = if out.timed_out {
            format!(
                "stopped at the time budget node.optimize_timeout_s = {} s after {} of {} \
                 iterations: the best so far",
                p.node.optimize_timeout_s, out.file.optimizer.iterations, p.optimizer.iterations
            )
        } else {
            String::new()
        };
        let mut response = OptimizeGaitResponse {
            success: true,
            message: budget_note.clone(),
            feasible,
            cost: e.cost,
            zmp_cost: e.zmp_cost,
            torque_cost: e.torque_cost,
            iterations: out.file.optimizer.iterations,
            evaluations: out.file.optimizer.evaluations,
            elapsed: out.file.optimizer.elapsed_s,
            seed: out.file.optimizer.seed,
            joint_names: self.ctx.robot.joint_names(),
            key_poses: plan.key_poses().poses.iter().flatten().copied().collect(),
        };
        if out.stopped {
            response.success = false;
            response.message = format!(
                "stopped at the caller's request after {} of {} iterations: the best so far \
                 (feasible: its cycle; its walk not checked), not applied",
                out.file.optimizer.iterations, p.optimizer.iterations
            );
            return ServiceOutcome {
                stopped: true,
                ..ServiceOutcome::answer(response)
            };
        }
        if !feasible {
            let why = if e.feasible {
                format!(
                    "the gait is feasible but its start or stop is not ({:?}); not applied",
                    walk.map(|w| w.violations).unwrap_or_default()
                )
            } else {
                format!("no feasible gait found ({:?}); not applied", e.violations)
            };
            response.message = if budget_note.is_empty() {
                why
            } else {
                format!("{budget_note}; {why}")
            };
            response.success = !r.apply;
            return ServiceOutcome::answer(response);
        }
        self.current = Some((spec, plan.key_poses().clone()));
        ServiceOutcome {
            response,
            apply: r.apply.then_some(plan),
            stopped: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::pipeline::context_for;

    /// The scheduling policy and nice value of each thread of this process whose name is
    /// `name`, by thread id, read from `/proc/self/task/<tid>/stat` (fields 41 and 19).
    fn threads_named(name: &str) -> Vec<(u64, i64, i64)> {
        let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for task in tasks.flatten() {
            let dir = task.path();
            let comm = std::fs::read_to_string(dir.join("comm")).unwrap_or_default();
            let stat = std::fs::read_to_string(dir.join("stat")).unwrap_or_default();
            let (Some(tid), true) = (
                task.file_name().to_str().and_then(|t| t.parse().ok()),
                comm.trim_end() == name,
            ) else {
                continue;
            };
            // The fields after the name in parentheses, from field 3 (the state) on.
            let Some(rest) = stat.rfind(')').map(|i| &stat[i + 2..]) else {
                continue;
            };
            let fields: Vec<&str> = rest.split(' ').collect();
            let field = |k: usize| fields.get(k - 3).and_then(|f| f.parse().ok());
            if let (Some(nice), Some(policy)) = (field(19), field(41)) {
                out.push((tid, policy, nice));
            }
        }
        out
    }

    /// The calling thread's scheduling policy and nice value.
    fn scheduling() -> (i32, i32) {
        // SAFETY: queries of the calling thread (pid and `who` 0 name it on Linux).
        unsafe {
            (
                libc::sched_getscheduler(0),
                libc::getpriority(libc::PRIO_PROCESS, 0),
            )
        }
    }

    /// An optimisation with two evaluation threads: every thread it runs on, seen while it runs,
    /// is at nice 19 (normal policy), and the caller's own scheduling is unchanged.
    #[test]
    fn the_optimisation_and_its_workers_run_at_nice_19() {
        let mut params = Params::default();
        params.optimizer.threads = 2;
        let ctx = context_for(&params).expect("the embedded robot");
        let mut service = GaitService::new(params, ctx);
        assert_eq!(service.priority(), Priority::Nice19);
        let r = OptimizeGaitRequest {
            iterations: 5,
            seed: 5,
            ..Default::default()
        };
        let done = std::sync::atomic::AtomicBool::new(false);
        let mut seen = std::collections::BTreeMap::new();
        let (answer, caller) = std::thread::scope(|scope| {
            let run = scope.spawn(|| {
                let before = scheduling();
                let out = service.optimise(&r);
                let after = scheduling();
                done.store(true, std::sync::atomic::Ordering::SeqCst);
                (out.response, (before, after))
            });
            while !done.load(std::sync::atomic::Ordering::SeqCst) {
                for (tid, policy, nice) in threads_named(OPTIMISE_THREAD) {
                    seen.insert(tid, (policy, nice));
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            run.join().expect("the optimisation")
        });
        assert!(answer.success, "{}", answer.message);
        assert!(answer.iterations >= 1, "{}", answer.iterations);
        assert_eq!(caller.0, caller.1, "the caller's scheduling changed");
        // The optimisation's own thread and at least one generation's two workers.
        assert!(seen.len() >= 3, "threads seen: {seen:?}");
        for (tid, &(policy, nice)) in &seen {
            let want = (i64::from(libc::SCHED_OTHER), 19);
            assert_eq!((policy, nice), want, "thread {tid}: {seen:?}");
        }
    }

    /// Records what it is told and asks to stop after iteration `stop_after` (0: never).
    #[derive(Default)]
    struct Watch {
        planned: Option<u32>,
        seen: Vec<u32>,
        stop_after: u32,
    }

    impl Observer for Watch {
        fn on_start(&mut self, planned_iterations: u32) {
            self.planned = Some(planned_iterations);
        }
        fn on_iteration(&mut self, report: &crate::optim::IterationReport) {
            self.seen.push(report.iteration);
        }
        fn should_stop(&mut self) -> bool {
            self.stop_after != 0 && self.seen.last() == Some(&self.stop_after)
        }
    }

    fn quick_service() -> GaitService {
        let mut params = Params::default();
        params.optimizer.threads = 1;
        let ctx = context_for(&params).expect("the embedded robot");
        GaitService::new(params, ctx)
    }

    /// An observer that only watches changes nothing (the same answer bit for bit as the
    /// service's own), and sees the planned count and every iteration in order.
    #[test]
    fn watching_changes_nothing() {
        let r = OptimizeGaitRequest {
            iterations: 4,
            seed: 11,
            ..Default::default()
        };
        let plain = quick_service().optimise(&r).response;
        let mut watch = Watch::default();
        let watched = quick_service().optimise_observed(&r, &mut watch);
        assert!(!watched.stopped);
        let mut a = watched.response;
        let mut b = plain;
        assert!(a.success, "{}", a.message);
        // Wall time differs; everything else is the same.
        (a.elapsed, b.elapsed) = (0.0, 0.0);
        assert_eq!(a, b);
        assert_eq!(watch.planned, Some(4));
        assert_eq!(watch.seen, [1, 2, 3, 4]);
    }

    /// A stop after iteration 25 of 40, with `apply`: the best so far, success false, nothing to
    /// apply, and the warm start untouched (the next request answers as a fresh service does).
    #[test]
    fn a_stop_returns_the_best_so_far_and_applies_nothing() {
        let r = OptimizeGaitRequest {
            iterations: 40,
            seed: 11,
            apply: true,
            ..Default::default()
        };
        let mut service = quick_service();
        let mut watch = Watch {
            stop_after: 25,
            ..Default::default()
        };
        let out = service.optimise_observed(&r, &mut watch);
        assert!(out.stopped);
        assert!(out.apply.is_none());
        let a = &out.response;
        assert!(!a.success);
        assert_eq!(a.iterations, 25);
        assert_eq!(a.evaluations, 1 + 20 * 25);
        assert!(
            a.message.contains("after 25 of 40 iterations") && a.message.contains("not applied"),
            "{}",
            a.message
        );
        assert!(a.cost.is_finite() && !a.key_poses.is_empty());
        // Feasible, so that keeping it as the warm start would change the next answer.
        assert!(a.feasible, "{a:?}");
        assert_eq!(watch.seen, (1..=25).collect::<Vec<u32>>());
        let mut next = service.optimise(&r).response;
        let mut fresh = quick_service().optimise(&r).response;
        (next.elapsed, fresh.elapsed) = (0.0, 0.0);
        assert_eq!(next, fresh, "the stopped run changed the warm start");
    }

    #[test]
    fn days_of_work_are_refused_naming_the_bound() {
        let r = OptimizeGaitRequest {
            population: 10_000,
            iterations: 100_000,
            ..Default::default()
        };
        let e = request_params(&Params::default(), &r).expect_err("1e9 evaluations");
        assert!(
            e.starts_with("iterations (optimizer.iterations)")
                && e.contains("max_evaluations = 100000"),
            "{e}"
        );
    }

    #[test]
    fn the_time_budget_ends_the_run_with_the_best_so_far() {
        let mut params = Params::default();
        params.node.optimize_timeout_s = 0.3;
        params.optimizer.max_evaluations = 100_000_000;
        params.optimizer.threads = 1;
        let ctx = context_for(&params).expect("the embedded robot");
        let mut service = GaitService::new(params, ctx);
        let r = OptimizeGaitRequest {
            iterations: 100_000,
            seed: 3,
            ..Default::default()
        };
        let started = std::time::Instant::now();
        let out = service.optimise(&r);
        let took = started.elapsed().as_secs_f64();
        let a = &out.response;
        assert!(a.success, "{}", a.message);
        assert!(
            a.message.contains("node.optimize_timeout_s = 0.3 s"),
            "{}",
            a.message
        );
        assert!(
            a.iterations >= 1 && a.iterations < 100_000,
            "{}",
            a.iterations
        );
        assert_eq!(a.evaluations, 1 + 20 * a.iterations);
        assert!(took < 30.0, "the budget of 0.3 s took {took} s");
        assert!(out.apply.is_none(), "nothing to apply without `apply`");
    }
}

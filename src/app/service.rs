//! What the node's `/optimize_gait` does, without the node: it maps a request onto the parameters
//! (0 or false: keep the configured value), validates it, optimises, checks the result over a
//! whole walk (standing, start, steps, stop), and, with `apply`, hands back the plan to stream. An
//! infeasible gait is reported, never handed back. An observer given to
//! [`GaitService::optimise_observed`] sees every iteration and may end the run (the node's action
//! cancels this way): the answer is then the best so far, never handed back to apply, and the
//! service's warm start is left as it was. The work runs on a thread of its own at the
//! lowest priority (nice 19 by default, see [`GaitService::with_priority`]), with the
//! evaluation workers it starts, so that it only takes the CPU the stream leaves.

use super::gait_cache::{CODE, Cached, GaitCache, WARM_REACH};
use super::gait_file::WalkChecked;
use super::params::{ParamError, Params, SharedParams};
use super::pipeline::optimize_within;
use super::problem::GaitProblem;
use crate::exec::{self, Priority};
use crate::gait::evaluate::{EvalScratch, evaluate};
use crate::gait::walker::{check_walk_stops, command_rate_violation};
use crate::gait::{GaitContext, GaitPlan, KeyPoses};
use crate::msgs::{OptimizeGaitRequest, OptimizeGaitResponse};
use crate::optim::{Observer, Silent};
use std::sync::Arc;
use std::time::{Duration, Instant};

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

/// Where a request's search starts (its `start` field).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// From the initial guess, as `re-gait optimize` does; a request the cache has the answer
    /// to (same settings; the same seed, or seed 0) is answered from it.
    Cold,
    /// From the cached gait of this robot and cost whose step parameters are nearest (within
    /// [`WARM_REACH`]); from the initial guess when there is none.
    Warm,
}

impl Start {
    /// The request's `start` field: `cold` (or empty) or `warm`.
    pub fn parse(s: &str) -> Result<Start, String> {
        match s {
            "" | "cold" => Ok(Start::Cold),
            "warm" => Ok(Start::Warm),
            other => Err(format!(
                "start = '{other}' is not a start: must be 'cold' (or empty) or 'warm'"
            )),
        }
    }
}

/// What a response's `started_from` says of the initial guess.
pub const FROM_INITIAL_GUESS: &str = "initial guess";
/// What a response's `started_from` says of an answer from the cache.
pub const FROM_CACHE: &str = "cache";

/// The service's optimiser for one robot context: the configured parameters (shared, so that the
/// node's parameter services can change them between runs: each run reads them at its start),
/// the gait cache (when there is one), and the priority its work runs at. A request starts where its `start`
/// says ([`Start`]), never silently from an earlier answer.
pub struct GaitService {
    params: SharedParams,
    ctx: Arc<GaitContext>,
    cache: Option<GaitCache>,
    priority: Priority,
}

impl GaitService {
    /// The service for the walker's robot context `ctx`, configured by `params`, without a cache.
    pub fn new(params: Params, ctx: Arc<GaitContext>) -> GaitService {
        GaitService {
            params: SharedParams::new(params),
            ctx,
            cache: None,
            priority: DEFAULT_PRIORITY,
        }
    }

    /// The service with its work run at `priority` (default [`DEFAULT_PRIORITY`]).
    pub fn with_priority(self, priority: Priority) -> GaitService {
        GaitService { priority, ..self }
    }

    /// The service keeping its gaits in `cache` (none: every request is optimised).
    pub fn with_cache(self, cache: Option<GaitCache>) -> GaitService {
        GaitService { cache, ..self }
    }

    /// The gait cache, when there is one.
    pub fn cache(&self) -> Option<&GaitCache> {
        self.cache.as_ref()
    }

    /// The priority an optimisation runs at.
    pub fn priority(&self) -> Priority {
        self.priority
    }

    /// The configured parameters now (a request's zero fields keep these).
    pub fn params(&self) -> Params {
        self.params.get()
    }

    /// A handle on the configured parameters: a change made through it applies from the next
    /// request on.
    pub fn shared_params(&self) -> SharedParams {
        self.params.clone()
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
        let began = Instant::now();
        let p = match request_params(&self.params.get(), r) {
            Ok(p) => p,
            Err(m) => return ServiceOutcome::answer(OptimizeGaitResponse::refused(m)),
        };
        let start = match Start::parse(&r.start) {
            Ok(s) => s,
            Err(m) => return ServiceOutcome::answer(OptimizeGaitResponse::refused(m)),
        };
        let spec = p.gait;
        // What the cache passed over, for the answer's message.
        let mut notes: Vec<String> = Vec::new();
        if let (Start::Cold, Some(cache)) = (start, &self.cache) {
            let (hit, skipped) = cache.exact(&self.ctx, &p, r.seed);
            notes.extend(skipped.into_iter().map(|s| format!("passed over {s}")));
            if let Some(hit) = hit {
                match self.answer_cached(&p, r, &hit, began) {
                    Ok(mut outcome) => {
                        for n in notes {
                            outcome.response.message.push_str("; ");
                            outcome.response.message.push_str(&n);
                        }
                        return outcome;
                    }
                    Err(why) => notes.push(format!("passed over {}: {why}", hit.path.display())),
                }
            }
        }
        let initial = || {
            KeyPoses::initial(&self.ctx, &spec)
                .map_err(|e| format!("no starting gait for these step parameters: {e}"))
        };
        let (key, warm_from) = match (start, &self.cache) {
            (Start::Warm, Some(cache)) => {
                let (near, skipped) = cache.nearest(&self.ctx, &p);
                notes.extend(skipped.into_iter().map(|s| format!("passed over {s}")));
                match near.map(|c| (c.file.key_poses(&self.ctx), c)) {
                    Some((Ok(k), c)) => (Ok(k), Some(file_name(&c.path))),
                    Some((Err(e), c)) => {
                        notes.push(format!("passed over {}: {e}", c.path.display()));
                        (initial(), None)
                    }
                    None => {
                        notes.push(format!(
                            "no cached gait within reach ({WARM_REACH} relative) for a warm start"
                        ));
                        (initial(), None)
                    }
                }
            }
            (Start::Warm, None) => {
                notes.push("no gait cache (node.gait_cache_dir: off) for a warm start".into());
                (initial(), None)
            }
            (Start::Cold, _) => (initial(), None),
        };
        let key = match key {
            Ok(k) => k,
            Err(m) => return ServiceOutcome::answer(OptimizeGaitResponse::refused(m)),
        };
        let problem = GaitProblem::new(
            self.ctx.clone(),
            spec,
            p.cost,
            key,
            p.optimizer.search_radius_rad,
        );
        let budget = Duration::from_secs_f64(p.node.optimize_timeout_s);
        let mut out = match optimize_within(&p, &problem, observer, Some(budget)) {
            Ok(o) => o,
            Err(e) => return ServiceOutcome::answer(OptimizeGaitResponse::refused(e.to_string())),
        };
        out.file.started_from = warm_from.clone();
        let plan = Arc::new(out.plan);
        let e = &out.file.evaluation;
        // A stopped run is never applied: its walk is not checked, so that the stop is quick.
        let walk = (!out.stopped).then(|| check_walk_stops(&plan, &p.cost));
        let walk_ok = e.feasible && walk.as_ref().is_none_or(|w| w.feasible);
        // Streamed at the node's rate, the commands must keep to the last guard's rule too.
        let rate = (walk_ok && !out.stopped)
            .then(|| command_rate_violation(&plan, &p.cost, 1.0 / p.node.servo_rate_hz))
            .flatten();
        let feasible = walk_ok && rate.is_none();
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
            started_from: match &warm_from {
                Some(f) => format!("cached gait {f}"),
                None => FROM_INITIAL_GUESS.into(),
            },
            cached: false,
        };
        if out.stopped {
            response.success = false;
            response.message = format!(
                "not applied: stopped at the caller's request after {} of {} iterations, the \
                 best so far (feasible: its cycle; its walk not checked)",
                out.file.optimizer.iterations, p.optimizer.iterations
            );
            return ServiceOutcome {
                stopped: true,
                ..ServiceOutcome::answer(response)
            };
        }
        if !feasible {
            let why = if let Some(r) = &rate {
                format!("not applied: {r}")
            } else if e.feasible {
                format!(
                    "not applied: the gait is feasible but its start or stop is not ({:?})",
                    walk.map(|w| w.violations).unwrap_or_default()
                )
            } else {
                format!("not applied: no feasible gait found ({:?})", e.violations)
            };
            notes.insert(0, why);
            if !budget_note.is_empty() {
                notes.insert(0, budget_note);
            }
            response.message = notes.join("; ");
            response.success = !r.apply;
            return ServiceOutcome::answer(response);
        }
        // Only a whole run is kept: a run cut short by the time budget is not what the same
        // request gives.
        if let (Some(cache), false) = (&self.cache, out.timed_out) {
            out.file.checked = Some(WalkChecked {
                code: CODE.into(),
                servo_rate_hz: p.node.servo_rate_hz,
            });
            match cache.store(&self.ctx, &p, &out.file) {
                Ok(path) => notes.push(format!("kept in the gait cache as {}", file_name(&path))),
                Err(e) => notes.push(format!("not kept in the gait cache: {e}")),
            }
        }
        if !budget_note.is_empty() {
            notes.insert(0, budget_note);
        }
        response.message = notes.join("; ");
        ServiceOutcome {
            response,
            apply: r.apply.then_some(plan),
            stopped: false,
        }
    }

    /// The answer from the cached gait `hit` for `r` (whose parameters are `p`): its plan rebuilt
    /// and evaluated again with today's code, refused (`Err`, why) when that no longer gives the
    /// cost it was kept with or when its walk's start or stop no longer checks.
    fn answer_cached(
        &self,
        p: &Params,
        r: &OptimizeGaitRequest,
        hit: &Cached,
        began: Instant,
    ) -> Result<ServiceOutcome, String> {
        let key = hit.file.key_poses(&self.ctx).map_err(|e| e.to_string())?;
        let plan =
            Arc::new(GaitPlan::new(self.ctx.clone(), p.gait, key).map_err(|e| e.to_string())?);
        let mut scratch = EvalScratch::new(&plan);
        let now = evaluate(&plan, &p.cost, &mut scratch, None);
        let kept = &hit.file.evaluation;
        let close = (now.cost - kept.cost).abs() <= 1e-9 * kept.cost.abs().max(1.0);
        if !(now.feasible && kept.feasible && close) {
            return Err(format!(
                "evaluated again it costs {} (feasible: {}), kept as {} (feasible: {})",
                now.cost, now.feasible, kept.cost, kept.feasible
            ));
        }
        let checked_here = hit.file.checked.as_ref().is_some_and(|c| {
            c.code == CODE && c.servo_rate_hz.to_bits() == p.node.servo_rate_hz.to_bits()
        });
        if !checked_here {
            let walk = check_walk_stops(&plan, &p.cost);
            if !walk.feasible {
                return Err(format!(
                    "its start or stop no longer checks ({:?})",
                    walk.violations
                ));
            }
            if let Some(why) = command_rate_violation(&plan, &p.cost, 1.0 / p.node.servo_rate_hz) {
                return Err(why);
            }
        }
        let o = &hit.file.optimizer;
        let response = OptimizeGaitResponse {
            success: true,
            message: format!(
                "answered from the gait cache: {} (found by {} in {} iterations, {} evaluations, \
                 seed {}; {}); ask another seed or start warm to optimise again",
                file_name(&hit.path),
                o.algorithm,
                o.iterations,
                o.evaluations,
                o.seed,
                if checked_here {
                    "its walk checks kept from this build"
                } else {
                    "its walk checked again"
                }
            ),
            feasible: true,
            cost: kept.cost,
            zmp_cost: kept.zmp_cost,
            torque_cost: kept.torque_cost,
            iterations: 0,
            evaluations: 1,
            elapsed: began.elapsed().as_secs_f64(),
            seed: o.seed,
            joint_names: self.ctx.robot.joint_names(),
            key_poses: plan.key_poses().poses.iter().flatten().copied().collect(),
            started_from: FROM_CACHE.into(),
            cached: true,
        };
        Ok(ServiceOutcome {
            response,
            apply: r.apply.then_some(plan),
            stopped: false,
        })
    }
}

/// A path's last part, for messages.
fn file_name(p: &std::path::Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::gait_file::GaitFile;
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

    /// A directory of its own under the system's temporary directory, removed when dropped.
    struct Scratch(std::path::PathBuf);

    impl Scratch {
        fn new(tag: &str) -> Scratch {
            let d = std::env::temp_dir().join(format!("re_gait_{tag}_{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&d);
            Scratch(d)
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// Small runs: 12 iterations of the default eda on one thread.
    fn small() -> Params {
        let mut p = Params::default();
        p.optimizer.threads = 1;
        p
    }

    fn request(seed: u64, start: &str) -> OptimizeGaitRequest {
        OptimizeGaitRequest {
            iterations: 12,
            seed,
            start: start.into(),
            ..Default::default()
        }
    }

    /// What `re-gait optimize` runs for `params` with `seed` and 12 iterations: its cost and
    /// key poses.
    fn offline(params: &Params, seed: u64) -> (f64, Vec<f64>) {
        let mut p = params.clone();
        p.optimizer.seed = seed;
        p.optimizer.iterations = 12;
        let problem = crate::app::pipeline::problem_for(&p, None).expect("problem");
        let out = crate::app::pipeline::optimize(&p, &problem, &mut Silent).expect("run");
        let key = out
            .plan
            .key_poses()
            .poses
            .iter()
            .flatten()
            .copied()
            .collect();
        (out.file.evaluation.cost, key)
    }

    /// A cold request with a seed is `re-gait optimize` with that seed, bit for bit, however
    /// often it is asked: nothing is carried over from the answer before (the service used to
    /// start again from its last optimum when the step parameters matched).
    #[test]
    fn a_cold_request_is_re_gait_optimize_with_its_seed() {
        let params = small();
        let ctx = context_for(&params).expect("the embedded robot");
        let mut service = GaitService::new(params.clone(), ctx);
        let (cost, key) = offline(&params, 21);
        for k in 0..3 {
            let a = service
                .optimise(&request(21, if k == 1 { "cold" } else { "" }))
                .response;
            assert!(a.success && a.feasible, "{}", a.message);
            assert_eq!(
                a.cost.to_bits(),
                cost.to_bits(),
                "request {k}: cost {} not {cost}",
                a.cost
            );
            assert_eq!(a.key_poses, key, "request {k}: other key poses");
            assert_eq!(a.started_from, FROM_INITIAL_GUESS);
            assert!(!a.cached);
        }
        let bad = service.optimise(&request(21, "hot")).response;
        assert!(!bad.success);
        assert!(bad.message.starts_with("start = 'hot'"), "{}", bad.message);
    }

    /// With a cache, the same request (same seed, or seed 0) is answered from it with the same
    /// gait and no search, also by a service started afresh on the same directory; another
    /// seed is optimised; a file that does not read is passed over and named.
    #[test]
    fn the_same_request_is_answered_from_the_cache() {
        let dir = Scratch::new("cache_same");
        let params = small();
        let ctx = context_for(&params).expect("the embedded robot");
        let cached = || {
            GaitService::new(params.clone(), ctx.clone()).with_cache(Some(GaitCache::new(&dir.0)))
        };
        let mut service = cached();
        let first = service.optimise(&request(5, "cold")).response;
        assert!(first.success && first.feasible, "{}", first.message);
        assert!(!first.cached);
        assert!(
            first.message.contains("kept in the gait cache"),
            "{}",
            first.message
        );
        std::fs::write(
            dir.0.join(format!("{}77.yaml", exact_prefix(&dir.0))),
            "not: [a gait",
        )
        .expect("a bad file");
        for (k, mut s) in [(0, service), (1, cached())] {
            for seed in [5, 0] {
                let a = s.optimise(&request(seed, "")).response;
                assert!(a.cached, "service {k}, seed {seed}: {}", a.message);
                assert_eq!(a.started_from, FROM_CACHE);
                assert_eq!(a.cost.to_bits(), first.cost.to_bits());
                assert_eq!(a.key_poses, first.key_poses);
                assert_eq!((a.iterations, a.seed), (0, 5));
                assert!(a.message.contains("passed over"), "{}", a.message);
            }
            let other = s.optimise(&request(6 + k, "")).response;
            assert!(!other.cached && other.success, "{}", other.message);
            assert_eq!(other.seed, 6 + k);
        }
    }

    /// A gait kept by this build carries what it passed (the walk and command checks, this
    /// build's code fingerprint, the servo rate); answered from the cache, those checks are
    /// not run again. Kept by other code, or checked at another servo rate, or with no record:
    /// they are run again, and the answer is the same gait.
    #[test]
    fn a_cached_answer_reruns_the_walk_checks_unless_this_build_made_them() {
        let dir = Scratch::new("cache_checked");
        let params = small();
        let ctx = context_for(&params).expect("the embedded robot");
        let mut service =
            GaitService::new(params.clone(), ctx).with_cache(Some(GaitCache::new(&dir.0)));
        let first = service.optimise(&request(5, "cold")).response;
        assert!(first.success && first.feasible, "{}", first.message);
        let path = std::fs::read_dir(&dir.0)
            .expect("the cache")
            .flatten()
            .map(|e| e.path())
            .find(|p| p.extension().is_some_and(|x| x == "yaml"))
            .expect("a cached gait");
        let text = std::fs::read_to_string(&path).expect("read");
        let file = GaitFile::from_yaml(&text).expect("a gait file");
        let record = WalkChecked {
            code: CODE.into(),
            servo_rate_hz: params.node.servo_rate_hz,
        };
        assert_eq!(file.checked.as_ref(), Some(&record));
        let kept = "its walk checks kept from this build";
        let again = "its walk checked again";
        let a = service.optimise(&request(5, "")).response;
        assert!(a.cached && a.message.contains(kept), "{}", a.message);
        let others = [
            Some(WalkChecked {
                code: "0123456789abcdef".into(),
                ..record.clone()
            }),
            Some(WalkChecked {
                servo_rate_hz: 2.0 * record.servo_rate_hz,
                ..record.clone()
            }),
            None,
        ];
        for other in others {
            let edited = GaitFile {
                checked: other.clone(),
                ..file.clone()
            };
            std::fs::write(&path, edited.to_yaml().expect("yaml")).expect("write");
            let b = service.optimise(&request(5, "")).response;
            assert!(b.cached && b.feasible, "{other:?}: {}", b.message);
            assert!(b.message.contains(again), "{other:?}: {}", b.message);
            assert_eq!(b.cost.to_bits(), first.cost.to_bits());
            assert_eq!(b.key_poses, first.key_poses);
        }
    }

    /// The family and settings part of the name of the one file in the cache `dir`.
    fn exact_prefix(dir: &std::path::Path) -> String {
        let name = std::fs::read_dir(dir)
            .expect("the cache")
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .find(|n| n.ends_with(".yaml"))
            .expect("a cached gait");
        let parts: Vec<&str> = name.split('-').collect();
        format!("{}-{}-", parts[0], parts[1])
    }

    /// A warm request starts at the nearest cached gait: for the same step parameters it ends
    /// no worse than that gait (the start is the search's first candidate), for steps 20 %
    /// longer it starts there too, and out of reach it starts from the initial guess and says
    /// so. Its result is kept apart: a cold request with the warm one's seed is still
    /// `re-gait optimize` with that seed.
    #[test]
    fn a_warm_request_starts_at_the_nearest_cached_gait() {
        let dir = Scratch::new("cache_warm");
        let params = small();
        let ctx = context_for(&params).expect("the embedded robot");
        let mut service =
            GaitService::new(params.clone(), ctx).with_cache(Some(GaitCache::new(&dir.0)));
        let mut long = request(5, "");
        long.iterations = 60;
        let base = service.optimise(&long).response;
        assert!(base.success && base.feasible, "{}", base.message);
        let mut warm = request(9, "warm");
        warm.iterations = 2;
        let a = service.optimise(&warm).response;
        assert!(
            a.started_from.starts_with("cached gait "),
            "{}",
            a.started_from
        );
        assert!(!a.cached);
        assert!(
            a.cost <= base.cost,
            "warm {} ended above its start {}",
            a.cost,
            base.cost
        );
        let mut cold = request(9, "");
        cold.iterations = 2;
        let c = service.optimise(&cold).response;
        assert_eq!(c.started_from, FROM_INITIAL_GUESS);
        assert!(
            c.cost > base.cost,
            "two iterations from the guess reached {}",
            c.cost
        );
        let mut near = warm.clone();
        near.step_length = 1.2 * params.gait.step_length_m;
        let n = service.optimise(&near).response;
        assert!(
            n.started_from.starts_with("cached gait "),
            "{}",
            n.started_from
        );
        let mut far = warm.clone();
        far.step_length = 3.0 * params.gait.step_length_m;
        far.step_period = 0.9 * params.gait.step_period_s;
        let f = service.optimise(&far).response;
        assert_eq!(f.started_from, FROM_INITIAL_GUESS, "{}", f.message);
        assert!(
            f.message.contains("no cached gait within reach"),
            "{}",
            f.message
        );
        // The cold request with seed 9 after the warm one with seed 9: optimised, as offline.
        let mut p9 = params.clone();
        p9.optimizer.iterations = 2;
        p9.optimizer.seed = 9;
        let problem = crate::app::pipeline::problem_for(&p9, None).expect("problem");
        let off = crate::app::pipeline::optimize(&p9, &problem, &mut Silent).expect("run");
        assert_eq!(c.cost.to_bits(), off.file.evaluation.cost.to_bits());
    }
}

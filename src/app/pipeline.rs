//! The offline pipeline, as `re-gait optimize`, `export` and `evaluate` and the node run it: the
//! robot the params name, its gait context, the optimisation problem, the configured optimiser,
//! and the outputs (`gait.yaml`, `trajectory.csv`, `walk.csv`, the pictures and the animation).

use super::gait_file::{FORMAT, GaitFile, GaitFileError, OptimizerRecord};
use super::params::{Algorithm, OptimizerParams, ParamError, Params};
use super::problem::GaitProblem;
use crate::gait::evaluate::{CostSettings, Evaluation, SampleRecord, record};
use crate::gait::export::trajectory_csv;
use crate::gait::walk::Walk;
use crate::gait::{GaitContext, GaitError, GaitPlan};
use crate::model::{ModelError, Robot, Side};
use crate::optim::{
    EdaError, GaussianEda, IterationReport, Observer, Pbilc, Problem, RunResult, RunSettings, run,
};
use crate::report;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The checked-in Robo-Erectus URDF, embedded so the program works from any directory.
pub const ROBO_ERECTUS_URDF: &str = include_str!("../../urdf/robo_erectus.urdf");

/// The paper's 7-link model, embedded like the default robot.
pub const SAGITTAL_URDF: &str = include_str!("../../urdf/re_sagittal7.urdf");

/// Why a step of the pipeline failed.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// A parameter is out of bounds, or the params file is unreadable.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// The URDF cannot be loaded, or lacks what the gait needs.
    #[error("{what}: {reason}")]
    Model {
        /// Which robot.
        what: String,
        /// Why: shown in the message, and so not an error source (which would show it twice on
        /// the command line's one line).
        reason: ModelError,
    },
    /// The gait cannot be built (the stand or a footprint out of reach, degenerate timing).
    #[error(transparent)]
    Gait(#[from] GaitError),
    /// A gait file is malformed or made for another robot.
    #[error(transparent)]
    GaitFile(#[from] GaitFileError),
    /// The optimiser's settings are refused.
    #[error(transparent)]
    Optimizer(#[from] EdaError),
    /// A file cannot be read or written.
    #[error("{what} {path}: {reason}")]
    Io {
        /// Reading or writing.
        what: &'static str,
        /// The file.
        path: String,
        /// Why (in the message, not as a chained source, so it is printed once).
        reason: std::io::Error,
    },
    /// Inputs that do not belong together (a gait for another robot).
    #[error("{0}")]
    Mismatch(String),
    /// The best candidate's key poses could not be repaired into a gait.
    #[error("the best candidate's key poses could not be repaired")]
    Unrepairable,
    /// No preset of that name.
    #[error("unknown preset '{0}' (known: paper)")]
    UnknownPreset(String),
}

/// The parameters of a named preset: `paper` (the 7-link model with the paper's EDA settings).
pub fn preset(name: &str) -> Result<Params, AppError> {
    match name {
        "paper" => Ok(Params::paper()),
        other => Err(AppError::UnknownPreset(other.to_string())),
    }
}

/// How a params `urdf` value names a robot built into the program: `embedded:robo_erectus` or
/// `embedded:re_sagittal7` (see [`EMBEDDED_ROBOTS`]). Any other non-empty value is a file path.
pub const EMBEDDED_PREFIX: &str = "embedded:";

/// The robots built into the program, by the name that follows [`EMBEDDED_PREFIX`]: they load
/// from any working directory.
pub const EMBEDDED_ROBOTS: [(&str, &str); 2] = [
    ("robo_erectus", ROBO_ERECTUS_URDF),
    ("re_sagittal7", SAGITTAL_URDF),
];

/// The URDF text of the embedded robot `name` (without the prefix).
pub fn embedded_urdf(name: &str) -> Option<&'static str> {
    EMBEDDED_ROBOTS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

/// Check a params `urdf` value that names an embedded robot (one that starts with
/// [`EMBEDDED_PREFIX`]) names one that exists; file paths are checked when they are read.
pub fn check_urdf_value(urdf: &str) -> Result<(), ParamError> {
    match urdf.strip_prefix(EMBEDDED_PREFIX) {
        Some(name) if embedded_urdf(name).is_none() => Err(unknown_embedded(urdf)),
        _ => Ok(()),
    }
}

fn unknown_embedded(urdf: &str) -> ParamError {
    let known: Vec<String> = EMBEDDED_ROBOTS
        .iter()
        .map(|(n, _)| format!("{EMBEDDED_PREFIX}{n}"))
        .collect();
    ParamError::Bound {
        field: "urdf".into(),
        value: format!("{urdf:?}"),
        bound: format!(
            "names no embedded robot (known: {}; or give a file path)",
            known.join(", ")
        ),
    }
}

/// Load the URDF at `path`, or the embedded Robo-Erectus. A path is always read from the file
/// system: a missing file is an error that names it, whatever its name.
pub fn load_robot(path: Option<&Path>) -> Result<Robot, AppError> {
    match path {
        Some(p) => Robot::from_urdf_file(p).map_err(|reason| AppError::Model {
            what: format!("loading {}", p.display()),
            reason,
        }),
        None => load_embedded("robo_erectus"),
    }
}

fn load_embedded(name: &str) -> Result<Robot, AppError> {
    let text =
        embedded_urdf(name).ok_or_else(|| unknown_embedded(&format!("{EMBEDDED_PREFIX}{name}")))?;
    Robot::from_urdf_str(text).map_err(|reason| AppError::Model {
        what: format!("loading the embedded {name}.urdf"),
        reason,
    })
}

/// Load the URDF the params name: empty, the embedded Robo-Erectus; `embedded:NAME`, one of the
/// [`EMBEDDED_ROBOTS`]; anything else, that file (which must exist: no fallback).
pub fn robot_for(params: &Params) -> Result<Robot, AppError> {
    let u = params.urdf.as_str();
    if u.is_empty() {
        return load_robot(None);
    }
    match u.strip_prefix(EMBEDDED_PREFIX) {
        Some(name) => load_embedded(name),
        None => load_robot(Some(Path::new(u))),
    }
}

/// The robot context for `params`: their robot, its roles (the `robot` section) checked against
/// it, standing with their pelvis drop.
pub fn context_for(params: &Params) -> Result<Arc<GaitContext>, AppError> {
    let robot = robot_for(params)?;
    let roles = params.roles(&robot);
    Ok(Arc::new(GaitContext::standing(
        Arc::new(robot),
        &roles,
        params.stand.pelvis_drop_m,
    )?))
}

/// The problem for `params`, warm-started from `warm` when given.
pub fn problem_for(params: &Params, warm: Option<&GaitFile>) -> Result<GaitProblem, AppError> {
    let ctx = context_for(params)?;
    let start = match warm {
        Some(f) => Some(f.key_poses(&ctx)?),
        None => None,
    };
    Ok(GaitProblem::from_params(ctx, params, start)?)
}

/// Fresh seed from the clock when `seed` is 0.
pub fn effective_seed(seed: u64) -> u64 {
    if seed != 0 {
        return seed;
    }
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(1);
    now.max(1)
}

/// The optimiser `params` choose (`optimizer.algorithm`), started at the problem's initial point
/// with spread `initial_sigma_rad`, run with `seed` (not 0): what `re-gait optimize` and the node
/// run.
pub fn run_configured<P: Problem>(
    params: &OptimizerParams,
    problem: &P,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<RunResult<P::Eval>, EdaError> {
    match params.algorithm {
        Algorithm::Pbilc => Ok(run_pbilc(params, problem, seed, observer)),
        Algorithm::Eda => run_eda(params, problem, seed, observer),
    }
}

/// The run settings `params` give.
fn run_settings(params: &OptimizerParams, seed: u64) -> RunSettings {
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
    params: &OptimizerParams,
    problem: &P,
    seed: u64,
    observer: &mut dyn Observer,
) -> RunResult<P::Eval> {
    let (lo, hi) = problem.bounds();
    let sigma = vec![params.initial_sigma_rad; problem.dim()];
    let mut opt = Pbilc::new(params.pbilc(), problem.initial(), &sigma, lo, hi);
    run(problem, &mut opt, &run_settings(params, seed), observer)
}

/// The eda as `params` configure it, like [`run_pbilc`]. The default optimiser.
pub fn run_eda<P: Problem>(
    params: &OptimizerParams,
    problem: &P,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<RunResult<P::Eval>, EdaError> {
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

/// The outcome of an optimisation, ready to write.
pub struct Optimized {
    /// The gait file.
    pub file: GaitFile,
    /// Its plan.
    pub plan: GaitPlan,
    /// Whether the time budget ended the run before its iterations were done.
    pub timed_out: bool,
    /// Whether the observer asked to end the run (a cancel), after the iteration it saw last.
    pub stopped: bool,
}

/// An observer that also ends the run at a deadline, and notes whether it or the inner observer
/// ended it.
struct Budget<'a> {
    inner: &'a mut dyn Observer,
    deadline: Option<Instant>,
    hit: bool,
    stopped: bool,
}

impl Observer for Budget<'_> {
    fn on_start(&mut self, planned_iterations: u32) {
        self.inner.on_start(planned_iterations);
    }

    fn on_iteration(&mut self, report: &IterationReport) {
        self.inner.on_iteration(report);
    }

    fn should_stop(&mut self) -> bool {
        if self.deadline.is_some_and(|d| Instant::now() >= d) {
            self.hit = true;
        }
        if !self.hit && self.inner.should_stop() {
            self.stopped = true;
        }
        self.hit || self.stopped
    }
}

/// Run the optimiser of `params` (`optimizer.algorithm`) from the problem's start.
pub fn optimize(
    params: &Params,
    problem: &GaitProblem,
    observer: &mut dyn Observer,
) -> Result<Optimized, AppError> {
    optimize_within(params, problem, observer, None)
}

/// [`optimize`], ended after the iteration under way once `budget` of wall time has passed (the
/// result is then the best so far, and `timed_out` says so).
pub fn optimize_within(
    params: &Params,
    problem: &GaitProblem,
    observer: &mut dyn Observer,
    budget: Option<Duration>,
) -> Result<Optimized, AppError> {
    let o = &params.optimizer;
    let seed = effective_seed(o.seed);
    let started = Instant::now();
    let mut budgeted = Budget {
        inner: observer,
        deadline: budget.map(|b| started + b),
        hit: false,
        stopped: false,
    };
    let result = run_configured(o, problem, seed, &mut budgeted)?;
    let (timed_out, stopped) = (budgeted.hit, budgeted.stopped);
    let elapsed = started.elapsed().as_secs_f64();
    let plan = problem.plan(&result.best.x).ok_or(AppError::Unrepairable)?;
    // The search may have scored the cycle over one step (a mirror-symmetric robot); the file
    // keeps the whole cycle's evaluation, as every later check of the gait computes it.
    let evaluation = if problem.half_cycle() {
        problem.evaluate_whole(&result.best.x)
    } else {
        result.best.eval
    };
    let ctx = problem.context();
    let file = GaitFile {
        format: FORMAT.into(),
        robot: ctx.robot.name().into(),
        spec: *problem.spec(),
        pelvis_drop_m: params.stand.pelvis_drop_m,
        cost: Some(params.cost),
        joint_names: ctx.robot.joint_names(),
        key_poses: GaitFile::entries(ctx, problem.spec(), plan.key_poses()),
        evaluation,
        optimizer: OptimizerRecord {
            algorithm: o.algorithm.as_str().into(),
            population: o.population,
            selected: o.selected,
            learning_rate: o.learning_rate,
            iterations: result.history.len() as u32,
            evaluations: result.evaluations,
            seed,
            elapsed_s: elapsed,
            samples_per_step: params.cost.samples_per_step,
            zmp_weight: params.cost.zmp_weight,
        },
        started_from: None,
        checked: None,
        history: result.history,
    };
    Ok(Optimized {
        file,
        plan,
        timed_out,
        stopped,
    })
}

/// Read a gait file.
pub fn read_gait(path: &Path) -> Result<GaitFile, AppError> {
    let text = std::fs::read_to_string(path).map_err(|reason| AppError::Io {
        what: "reading",
        path: path.display().to_string(),
        reason,
    })?;
    Ok(GaitFile::from_yaml(&text)?)
}

/// The plan of an existing gait file, and the cost settings to write its outputs with (the
/// file's own when it records them, else `params`'). The params are adjusted to the file: its
/// stand, and the paper's model when the file is for it and the params name no URDF.
pub fn gait_of_file(
    mut params: Params,
    file: &GaitFile,
) -> Result<(GaitPlan, CostSettings), AppError> {
    if file.robot == "re_sagittal7" && params.urdf.is_empty() {
        params.urdf = format!("{EMBEDDED_PREFIX}re_sagittal7");
    }
    params.stand.pelvis_drop_m = file.pelvis_drop_m;
    let ctx = context_for(&params)?;
    if ctx.robot.name() != file.robot {
        return Err(AppError::Mismatch(format!(
            "the gait is for robot '{}' but the URDF is '{}'",
            file.robot,
            ctx.robot.name()
        )));
    }
    let key = file.key_poses(&ctx)?;
    let plan = GaitPlan::new(ctx, file.spec, key)?;
    Ok((plan, file.cost.unwrap_or(params.cost)))
}

fn write_file(path: &Path, text: &str) -> Result<(), AppError> {
    std::fs::write(path, text).map_err(|reason| AppError::Io {
        what: "writing",
        path: path.display().to_string(),
        reason,
    })
}

/// Write `gait.yaml`, `trajectory.csv` (1 kHz, two cycles), `walk.csv` and the animation of a
/// whole walk of [`WALK_STEPS`] steps, and the pictures into `dir`. Returns the walk's
/// evaluation: the caller warns when it is not feasible.
pub fn write_outputs(
    dir: &Path,
    file: &GaitFile,
    plan: &GaitPlan,
    settings: &CostSettings,
) -> Result<Evaluation, AppError> {
    std::fs::create_dir_all(dir).map_err(|reason| AppError::Io {
        what: "creating",
        path: dir.display().to_string(),
        reason,
    })?;
    let w = |name: &str, text: &str| write_file(&dir.join(name), text);
    w("gait.yaml", &file.to_yaml()?)?;
    // The walk and the cycle are recorded, and their files made, side by side: neither needs the
    // other.
    let (walk, cycle) = std::thread::scope(|scope| {
        let walk = scope.spawn(|| {
            walk_records(plan, settings, WALK_STEPS).map(|(eval, walk)| {
                let csv = trajectory_csv(&file.joint_names, &walk);
                (eval, csv, report::animation::walk_svg(plan, &walk))
            })
        });
        let dt = 0.001;
        let count = (2.0 * plan.spec().cycle_s() / dt).round() as usize;
        let (_, records) = record(plan, settings, 0.0, count, dt);
        let csv = trajectory_csv(&file.joint_names, &records);
        let cycle = (csv, records);
        match walk.join() {
            Ok(walk) => (walk, cycle),
            Err(panic) => std::panic::resume_unwind(panic),
        }
    });
    let (trajectory, records) = cycle;
    // As when they were made one after the other: the cycle's file even if the walk failed.
    w("trajectory.csv", &trajectory)?;
    let (walk_eval, walk_csv, animation) = walk?;
    w("walk.csv", &walk_csv)?;
    w("animation.svg", &animation)?;
    pictures(dir, file, plan, &records)?;
    Ok(walk_eval)
}

/// Steps of the walk written to `walk.csv`.
pub const WALK_STEPS: i64 = 10;

/// A whole walk at 1 kHz: 0.5 s of standing, the start, `steps` steps with the last one closing
/// beside the stance foot, the stop, and 0.5 s of standing.
pub fn walk_records(
    plan: &GaitPlan,
    settings: &CostSettings,
    steps: i64,
) -> Result<(Evaluation, Vec<SampleRecord>), AppError> {
    let shift = (2.0 * plan.spec().step_period_s).max(1.0);
    let mut motion = Walk::new(Arc::new(plan.clone()), 0.0, shift).map_err(|e| GaitError::Ik {
        what: "the start of the walk".into(),
        source: e,
    })?;
    motion.stop_at(steps).map_err(|e| GaitError::Ik {
        what: "the stop of the walk".into(),
        source: e,
    })?;
    let end = motion.end_time().unwrap_or(0.0);
    let dt = 0.001;
    let count = ((end + 1.0) / dt).round() as usize;
    Ok(record(&motion, settings, -0.5, count, dt))
}

fn pictures(
    dir: &Path,
    file: &GaitFile,
    plan: &GaitPlan,
    records: &[SampleRecord],
) -> Result<(), AppError> {
    let w = |name: &str, text: String| write_file(&dir.join(name), &text);
    let conv: Vec<report::ConvergencePoint> = file
        .history
        .iter()
        .map(|h| report::ConvergencePoint {
            iteration: h.iteration,
            best: h.best,
            mean: h.mean,
            best_so_far: h.best_so_far,
        })
        .collect();
    w(
        "convergence.svg",
        report::convergence_svg(&conv, "Cost over iterations"),
    )?;
    let every = (file.history.len() / 10).max(1);
    let snaps: Vec<report::GaussianSnapshot> = file
        .history
        .iter()
        .enumerate()
        .filter(|(i, _)| i % every == 0 || *i + 1 == file.history.len())
        .map(|(_, h)| report::GaussianSnapshot {
            iteration: h.iteration,
            mean: h.tracked_mean,
            sigma: h.tracked_sigma,
        })
        .collect();
    let ctx = plan.context();
    let leg = ctx.leg_joints(Side::Left);
    let var_joint = &ctx.robot.joints()[leg[0]];
    let var_name = format!("toe_off.{}", var_joint.name);
    let (lo, hi) = snaps
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), s| {
            (l.min(s.mean - 4.0 * s.sigma), h.max(s.mean + 4.0 * s.sigma))
        });
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (var_joint.limits.lower, var_joint.limits.upper)
    };
    w(
        "probability_model.svg",
        report::probability_model_svg(&var_name, &snaps, lo, hi),
    )?;
    let one_cycle: Vec<&SampleRecord> = records
        .iter()
        .filter(|r| r.sample.t < plan.spec().cycle_s())
        .collect();
    let times: Vec<f64> = one_cycle.iter().map(|r| r.sample.t).collect();
    let legs: Vec<usize> = Side::BOTH
        .iter()
        .flat_map(|s| ctx.leg_joints(*s).to_vec())
        .collect();
    let names: Vec<String> = legs
        .iter()
        .map(|&j| ctx.robot.joints()[j].name.clone())
        .collect();
    let torques: Vec<Vec<f64>> = legs
        .iter()
        .map(|&j| one_cycle.iter().map(|r| r.tau[j]).collect())
        .collect();
    let limit = legs
        .iter()
        .map(|&j| ctx.robot.joints()[j].limits.effort)
        .fold(0.0, f64::max);
    w(
        "torques.svg",
        report::torques_svg(&times, &names, &torques, limit),
    )?;
    let zmp: Vec<(f64, f64)> = one_cycle.iter().map(|r| (r.zmp.x, r.zmp.y)).collect();
    let desired: Vec<(f64, f64)> = one_cycle
        .iter()
        .map(|r| (r.desired.x, r.desired.y))
        .collect();
    let com: Vec<(f64, f64)> = one_cycle.iter().map(|r| (r.com.x, r.com.y)).collect();
    let mut support: Vec<report::Polygon> = Vec::new();
    let mut last = None;
    for r in &one_cycle {
        let key = (r.sample.phase as u8, r.sample.step);
        if last != Some(key) {
            last = Some(key);
            support.push(report::Polygon {
                label: format!("{:?} (step {})", r.sample.phase, r.sample.step),
                vertices: r.support.iter().map(|v| (v.x, v.y)).collect(),
            });
        }
    }
    w("zmp.svg", report::zmp_svg(&zmp, &desired, &com, &support))
}

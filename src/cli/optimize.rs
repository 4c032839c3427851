//! `re-gait optimize`, `re-gait export` and `re-gait evaluate`: the offline gait workflow.

use anyhow::{Context, Result, bail};
use clap::Args;
use re_gait::gait::evaluate::{CostSettings, record};
use re_gait::gait::export::trajectory_csv;
use re_gait::gait::file::{FORMAT, GaitFile, OptimizerRecord};
use re_gait::gait::{GaitContext, GaitPlan};
use re_gait::model::Robot;
use re_gait::optim::{GaitProblem, IterationReport, Observer, Problem, run_configured};
use re_gait::params::{Algorithm, Params};
use re_gait::report;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The paper's 7-link model, embedded like the default robot.
const SAGITTAL_URDF: &str = include_str!("../../urdf/re_sagittal7.urdf");

/// Where the parameters come from, and command-line overrides.
#[derive(Args, Debug, Clone, Default)]
pub struct ParamArgs {
    /// A ROS 2 params file (`re_gait: ros__parameters: ...`).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// A named preset: `paper` (the 7-link model with the paper's EDA settings).
    #[arg(long)]
    pub preset: Option<String>,
    /// The URDF (overrides the params file).
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Step length, m.
    #[arg(long)]
    pub step_length: Option<f64>,
    /// Step height, m.
    #[arg(long)]
    pub step_height: Option<f64>,
    /// Step period, s.
    #[arg(long)]
    pub step_period: Option<f64>,
    /// beta_f, the ZMP weight.
    #[arg(long)]
    pub zmp_weight: Option<f64>,
    /// Samples per step.
    #[arg(long)]
    pub samples_per_step: Option<u32>,
    /// RNG seed (0: fresh).
    #[arg(long)]
    pub seed: Option<u64>,
    /// The optimiser: `eda` (the default) or `pbilc` (the paper's).
    #[arg(long)]
    pub algorithm: Option<Algorithm>,
    /// Iterations.
    #[arg(long)]
    pub iterations: Option<u32>,
    /// Population P.
    #[arg(long)]
    pub population: Option<u32>,
    /// Selected Q (eda: mu, the best mirrored pairs that enter the mean).
    #[arg(long)]
    pub selected: Option<u32>,
    /// Learning rate alpha (PBILc only).
    #[arg(long)]
    pub learning_rate: Option<f64>,
    /// Evaluation threads.
    #[arg(long)]
    pub threads: Option<u32>,
}

impl ParamArgs {
    /// The validated parameters.
    pub fn resolve(&self) -> Result<Params> {
        let mut p = match (&self.params, self.preset.as_deref()) {
            (Some(_), Some(_)) => bail!("give --params or --preset, not both"),
            (Some(f), None) => Params::from_file(f)?,
            (None, Some("paper")) => Params::paper(),
            (None, Some(other)) => bail!("unknown preset '{other}' (known: paper)"),
            (None, None) => Params::default(),
        };
        if let Some(u) = &self.urdf {
            p.urdf = u.display().to_string();
        }
        let g = &mut p.gait;
        set(&mut g.step_length_m, self.step_length);
        set(&mut g.step_height_m, self.step_height);
        set(&mut g.step_period_s, self.step_period);
        set(&mut p.cost.zmp_weight, self.zmp_weight);
        set(&mut p.cost.samples_per_step, self.samples_per_step);
        let o = &mut p.optimizer;
        set(&mut o.seed, self.seed);
        set(&mut o.algorithm, self.algorithm);
        set(&mut o.iterations, self.iterations);
        set(&mut o.population, self.population);
        set(&mut o.selected, self.selected);
        set(&mut o.learning_rate, self.learning_rate);
        set(&mut o.threads, self.threads);
        p.validate()?;
        Ok(p)
    }
}

fn set<T>(slot: &mut T, v: Option<T>) {
    if let Some(v) = v {
        *slot = v;
    }
}

/// Load the URDF the params name: a file, or one of the two checked-in robots (embedded, so the
/// binary works from any directory).
pub fn robot_for(params: &Params) -> Result<Robot> {
    let u = params.urdf.as_str();
    if u.is_empty() {
        return super::model::load_robot(None);
    }
    let path = Path::new(u);
    if !path.exists() && path.file_name().is_some_and(|f| f == "re_sagittal7.urdf") {
        return Robot::from_urdf_str(SAGITTAL_URDF)
            .context("loading the embedded re_sagittal7.urdf");
    }
    if !path.exists() && path.file_name().is_some_and(|f| f == "robo_erectus.urdf") {
        return super::model::load_robot(None);
    }
    super::model::load_robot(Some(path))
}

/// The robot context for `params`.
pub fn context_for(params: &Params) -> Result<Arc<GaitContext>> {
    Ok(Arc::new(GaitContext::standing(
        Arc::new(robot_for(params)?),
        params.stand.pelvis_drop_m,
    )?))
}

/// The problem for `params`, warm-started from `warm` when given.
pub fn problem_for(params: &Params, warm: Option<&GaitFile>) -> Result<GaitProblem> {
    let ctx = context_for(params)?;
    let start = match warm {
        Some(f) => Some(f.key_poses(&ctx)?),
        None => None,
    };
    Ok(GaitProblem::from_params(ctx, params, start)?)
}

/// `re-gait optimize`.
#[derive(Args, Debug)]
pub struct OptimizeArgs {
    #[command(flatten)]
    params: ParamArgs,
    /// Start from this gait file's key poses.
    #[arg(long)]
    warm_start: Option<PathBuf>,
    /// Print no progress line.
    #[arg(long)]
    quiet: bool,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

struct Progress {
    quiet: bool,
    total: u32,
}

impl Observer for Progress {
    fn on_iteration(&mut self, r: &IterationReport) {
        if !self.quiet {
            eprintln!(
                "iteration {:>4}/{} evaluations {:>6} best {:>12.6} mean {:>12.6} best so far {:>12.6}{}",
                r.iteration,
                self.total,
                r.evaluations,
                r.best,
                r.mean,
                r.best_so_far,
                if r.feasible {
                    " feasible"
                } else {
                    " infeasible"
                }
            );
        }
    }
}

/// The outcome of an optimisation, ready to write.
pub struct Optimized {
    /// The gait file.
    pub file: GaitFile,
    /// Its plan.
    pub plan: GaitPlan,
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

/// Run the optimiser of `params` (`optimizer.algorithm`) from the problem's start.
pub fn optimize(
    params: &Params,
    problem: &GaitProblem,
    observer: &mut dyn Observer,
) -> Result<Optimized> {
    let o = &params.optimizer;
    let seed = effective_seed(o.seed);
    let started = std::time::Instant::now();
    let result = run_configured(o, problem, seed, observer)?;
    let elapsed = started.elapsed().as_secs_f64();
    let plan = problem
        .plan(&result.best.x)
        .context("the best candidate's key poses could not be repaired")?;
    let ctx = problem.context();
    let file = GaitFile {
        format: FORMAT.into(),
        robot: ctx.robot.name().into(),
        spec: *problem.spec(),
        pelvis_drop_m: params.stand.pelvis_drop_m,
        joint_names: ctx.robot.joint_names(),
        key_poses: GaitFile::entries(ctx, problem.spec(), plan.key_poses()),
        evaluation: result.best.eval,
        optimizer: OptimizerRecord {
            algorithm: o.algorithm.as_str().into(),
            population: o.population,
            selected: o.selected,
            learning_rate: o.learning_rate,
            iterations: o.iterations,
            evaluations: result.evaluations,
            seed,
            elapsed_s: elapsed,
            samples_per_step: params.cost.samples_per_step,
            zmp_weight: params.cost.zmp_weight,
        },
        history: result.history,
    };
    Ok(Optimized { file, plan })
}

/// `re-gait optimize ... --out DIR`.
pub fn run_optimize(a: OptimizeArgs) -> Result<()> {
    let params = a.params.resolve()?;
    let warm = match &a.warm_start {
        Some(p) => Some(read_gait(p)?),
        None => None,
    };
    let problem = problem_for(&params, warm.as_ref())?;
    let mut progress = Progress {
        quiet: a.quiet,
        total: params.optimizer.iterations,
    };
    let out = optimize(&params, &problem, &mut progress)?;
    // The outputs and their walk check use the bounds themselves, not the search's margin.
    write_outputs(&a.out, &out.file, &out.plan, &params.cost.settings())?;
    let e = &out.file.evaluation;
    println!(
        "cost {:.6} (zmp {:.6}, torque {:.6}) feasible {} min margin {:.4} m max torque {:.3} N m, {} evaluations in {:.2} s, seed {} -> {}",
        e.cost,
        e.zmp_cost,
        e.torque_cost,
        e.feasible,
        e.min_margin_m,
        e.max_torque_nm,
        out.file.optimizer.evaluations,
        out.file.optimizer.elapsed_s,
        out.file.optimizer.seed,
        a.out.display()
    );
    Ok(())
}

/// Read a gait file.
pub fn read_gait(path: &Path) -> Result<GaitFile> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    GaitFile::from_yaml(&text).with_context(|| format!("in {}", path.display()))
}

/// Write `gait.yaml`, `trajectory.csv` (1 kHz, two cycles) and the pictures into `dir`.
pub fn write_outputs(
    dir: &Path,
    file: &GaitFile,
    plan: &GaitPlan,
    settings: &CostSettings,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let w = |name: &str, text: &str| -> Result<()> {
        let p = dir.join(name);
        std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))
    };
    w("gait.yaml", &file.to_yaml())?;
    let dt = 0.001;
    let count = (2.0 * plan.spec().cycle_s() / dt).round() as usize;
    let (_, records) = record(plan, settings, 0.0, count, dt);
    w(
        "trajectory.csv",
        &trajectory_csv(&file.joint_names, &records),
    )?;
    let (walk_eval, walk) = walk_records(plan, settings, WALK_STEPS)?;
    w("walk.csv", &trajectory_csv(&file.joint_names, &walk))?;
    w("animation.svg", &report::animation::walk_svg(plan, &walk))?;
    if !walk_eval.feasible {
        eprintln!(
            "warning: the walk from standing through {WALK_STEPS} steps and back is not feasible: {:?}",
            walk_eval.violations
        );
    }
    pictures(dir, file, plan, &records)
}

/// Steps of the walk written to `walk.csv`.
pub const WALK_STEPS: i64 = 10;

/// A whole walk at 1 kHz: 0.5 s of standing, the start, `steps` steps with the last one closing
/// beside the stance foot, the stop, and 0.5 s of standing.
pub fn walk_records(
    plan: &GaitPlan,
    settings: &CostSettings,
    steps: i64,
) -> Result<(
    re_gait::gait::evaluate::Evaluation,
    Vec<re_gait::gait::evaluate::SampleRecord>,
)> {
    let shift = (2.0 * plan.spec().step_period_s).max(1.0);
    let mut motion = re_gait::gait::motion::Motion::new(Arc::new(plan.clone()), 0.0, shift)
        .context("building the start of the walk")?;
    motion
        .stop_at(steps)
        .context("building the stop of the walk")?;
    let end = motion.end_time().unwrap_or(0.0);
    let dt = 0.001;
    let count = ((end + 1.0) / dt).round() as usize;
    Ok(record(&motion, settings, -0.5, count, dt))
}

fn pictures(
    dir: &Path,
    file: &GaitFile,
    plan: &GaitPlan,
    records: &[re_gait::gait::evaluate::SampleRecord],
) -> Result<()> {
    let w = |name: &str, text: String| -> Result<()> {
        let p = dir.join(name);
        std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))
    };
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
    let leg = ctx.leg_joints(re_gait::model::Side::Left);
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
    let one_cycle: Vec<&re_gait::gait::evaluate::SampleRecord> = records
        .iter()
        .filter(|r| r.sample.t < plan.spec().cycle_s())
        .collect();
    let times: Vec<f64> = one_cycle.iter().map(|r| r.sample.t).collect();
    let legs: Vec<usize> = re_gait::model::Side::BOTH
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

/// `re-gait export GAIT.yaml --out DIR`.
#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The gait file.
    gait: PathBuf,
    #[command(flatten)]
    params: ParamArgs,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

/// Write the trajectory and pictures of an existing gait.
pub fn run_export(a: ExportArgs) -> Result<()> {
    let mut params = a.params.resolve()?;
    let file = read_gait(&a.gait)?;
    if file.robot == "re_sagittal7" && params.urdf.is_empty() {
        params.urdf = "urdf/re_sagittal7.urdf".into();
    }
    params.stand.pelvis_drop_m = file.pelvis_drop_m;
    let ctx = context_for(&params)?;
    if ctx.robot.name() != file.robot {
        bail!(
            "the gait is for robot '{}' but the URDF is '{}'",
            file.robot,
            ctx.robot.name()
        );
    }
    let key = file.key_poses(&ctx)?;
    let plan = GaitPlan::new(ctx, file.spec, key)?;
    let settings = params.cost.settings();
    write_outputs(&a.out, &file, &plan, &settings)?;
    println!("wrote {}", a.out.display());
    Ok(())
}

/// `re-gait evaluate`.
#[derive(Args, Debug)]
pub struct EvaluateArgs {
    #[command(flatten)]
    params: ParamArgs,
    /// Print the variables' names, bounds and start as one JSON object, then exit.
    #[arg(long)]
    describe: bool,
}

/// Serve the cost function over stdin/stdout, one JSON array in, one JSON object out, per line.
pub fn run_evaluate(a: EvaluateArgs) -> Result<()> {
    let params = a.params.resolve()?;
    let problem = problem_for(&params, None)?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if a.describe {
        let (lo, hi) = problem.bounds();
        let d = serde_json::json!({
            "names": problem.names(),
            "lower": lo,
            "upper": hi,
            "initial": problem.initial(),
        });
        writeln!(out, "{d}")?;
        return Ok(());
    }
    let mut scratch = problem.scratch();
    for (n, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let x: Vec<f64> = serde_json::from_str(&line)
            .with_context(|| format!("stdin line {}: expected a JSON array of numbers", n + 1))?;
        if x.len() != problem.dim() {
            bail!(
                "stdin line {}: expected {} numbers, got {}",
                n + 1,
                problem.dim(),
                x.len()
            );
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            bail!("stdin line {}: value {} is not finite", n + 1, i);
        }
        let e = problem.evaluate(&x, &mut scratch);
        let cost = if e.cost.is_finite() { e.cost } else { f64::MAX };
        writeln!(
            out,
            "{}",
            serde_json::json!({"cost": cost, "feasible": e.feasible, "zmp": e.zmp_cost, "torque": e.torque_cost})
        )?;
        out.flush()?;
    }
    Ok(())
}

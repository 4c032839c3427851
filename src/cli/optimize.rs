//! `re-gait optimize`, `re-gait export` and `re-gait evaluate`: the offline gait workflow, as
//! thin wrappers over [`re_gait::app::pipeline`].

use super::progress::{Progress, Style};
use anyhow::{Context, Result, bail};
use clap::Args;
use re_gait::app::params::{Algorithm, Params};
use re_gait::app::pipeline::{self, WALK_STEPS};
use re_gait::gait::evaluate::Evaluation;
use re_gait::optim::Problem;
use std::io::{BufRead, Write};
use std::path::PathBuf;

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
            (None, Some(name)) => pipeline::preset(name)?,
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

/// `re-gait optimize`.
#[derive(Args, Debug)]
pub struct OptimizeArgs {
    #[command(flatten)]
    params: ParamArgs,
    /// Start from this gait file's key poses.
    #[arg(long)]
    warm_start: Option<PathBuf>,
    /// Show no progress (otherwise a bar redrawn in place on a terminal, one line per iteration
    /// elsewhere).
    #[arg(long)]
    quiet: bool,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

/// `re-gait optimize ... --out DIR`.
pub fn run_optimize(a: OptimizeArgs) -> Result<()> {
    let params = a.params.resolve()?;
    let warm = match &a.warm_start {
        Some(p) => Some(pipeline::read_gait(p)?),
        None => None,
    };
    let problem = pipeline::problem_for(&params, warm.as_ref())?;
    let mut progress = Progress::new(Style::for_stderr(a.quiet), params.optimizer.iterations);
    let out = pipeline::optimize(&params, &problem, &mut progress);
    progress.finish();
    let out = out?;
    // The outputs and their walk check use the bounds themselves, not the search's margin.
    let walk = pipeline::write_outputs(&a.out, &out.file, &out.plan, &params.cost)?;
    warn_walk(&walk);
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

/// Warn when the walk written to `walk.csv` breaks a constraint.
fn warn_walk(walk: &Evaluation) {
    if !walk.feasible {
        eprintln!(
            "warning: the walk from standing through {WALK_STEPS} steps and back is not feasible: {:?}",
            walk.violations
        );
    }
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
    let params = a.params.resolve()?;
    let file = pipeline::read_gait(&a.gait)?;
    let (plan, settings) = pipeline::gait_of_file(params, &file)?;
    let walk = pipeline::write_outputs(&a.out, &file, &plan, &settings)?;
    warn_walk(&walk);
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
    let problem = pipeline::problem_for(&params, None)?;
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

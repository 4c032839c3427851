//! The gait as an optimisation problem: the variables are the stance leg's joint angles at the
//! three key poses of a step; each candidate becomes key poses (swing leg repaired by inverse
//! kinematics), a spline gait, and a dense evaluation of the paper's cost and constraints.
//!
//! The cost is the periodic gait's. The constraints are also checked, more coarsely, on the walk
//! from the stand and back (the weight shift, the first step, a closing step and the settle), which
//! interpolate between the gait's states and can break a bound the cycle keeps; and every bound is
//! kept [`SEARCH_MARGIN`] inside, so the optimum, pushed against its active bounds at the sampled
//! instants, still passes the node's check of the whole walk at 1 kHz against the bounds
//! themselves (without the margin a default run's best gait broke the torque limit by 3e-7 N m
//! between samples and was refused).

use super::params::Params;
use crate::gait::evaluate::{
    CostSettings, EvalScratch, Evaluation, PENALTY, Violations, constraints_at, evaluate,
};
use crate::gait::walk::Walk;
use crate::gait::walker::shift_duration;
use crate::gait::{GaitContext, GaitPlan, GaitSpec, KeyPoses};
use crate::model::Side;
use crate::optim::{Problem, Score, Scored};
use std::sync::Arc;

impl Scored for Evaluation {
    fn score(&self) -> Score {
        Score {
            cost: self.cost,
            feasible: self.feasible,
        }
    }
}

/// The fraction of every bound the search keeps clear (see the module docs).
pub const SEARCH_MARGIN: f64 = 0.01;

/// Steps of the walk whose start and stop transitions are checked (the stop follows step 2).
const WALK_CHECK_STEPS: i64 = 2;

/// Sampling interval of the walk check, s (or the cycle's own, when that is coarser: the paper's
/// s_n = 10 per gait would otherwise spend most of its time on the walk).
const WALK_CHECK_DT_S: f64 = 0.02;

/// The gait optimisation problem.
#[derive(Clone, Debug)]
pub struct GaitProblem {
    ctx: Arc<GaitContext>,
    spec: GaitSpec,
    settings: CostSettings,
    start: KeyPoses,
    initial: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    names: Vec<String>,
}

impl GaitProblem {
    /// The problem around `start`, each variable searched within `radius_rad` of its start and
    /// within its URDF limits.
    pub fn new(
        ctx: Arc<GaitContext>,
        spec: GaitSpec,
        settings: CostSettings,
        start: KeyPoses,
        radius_rad: f64,
    ) -> GaitProblem {
        let initial = start.decision(&ctx);
        let leg = ctx.leg_joints(Side::Left).to_vec();
        let joints = ctx.robot.joints();
        let mut lower = Vec::with_capacity(initial.len());
        let mut upper = Vec::with_capacity(initial.len());
        let mut names = Vec::with_capacity(initial.len());
        for (k, key) in ["toe_off", "apex", "heel_strike"].iter().enumerate() {
            for (i, &j) in leg.iter().enumerate() {
                let l = joints[j].limits;
                let x = initial[k * leg.len() + i];
                lower.push((x - radius_rad).max(l.lower));
                upper.push((x + radius_rad).min(l.upper));
                names.push(format!("{key}.{}", joints[j].name));
            }
        }
        let settings = CostSettings {
            constraint_margin: SEARCH_MARGIN,
            ..settings
        };
        GaitProblem {
            ctx,
            spec,
            settings,
            start,
            initial,
            lower,
            upper,
            names,
        }
    }

    /// The problem `params` describe, from `start` (default: the physically reasoned first guess).
    pub fn from_params(
        ctx: Arc<GaitContext>,
        params: &Params,
        start: Option<KeyPoses>,
    ) -> Result<GaitProblem, crate::gait::GaitError> {
        let spec = params.gait;
        let start = match start {
            Some(k) => k,
            None => KeyPoses::initial(&ctx, &spec)?,
        };
        Ok(GaitProblem::new(
            ctx,
            spec,
            params.cost,
            start,
            params.optimizer.search_radius_rad,
        ))
    }

    /// Variable names, `<key pose>.<joint>`.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The gait of a candidate (None when its key poses cannot be repaired).
    pub fn plan(&self, x: &[f64]) -> Option<GaitPlan> {
        let key = KeyPoses::from_decision(&self.ctx, &self.spec, x, &self.start).ok()?;
        GaitPlan::new(self.ctx.clone(), self.spec, key).ok()
    }

    /// The step parameters.
    pub fn spec(&self) -> &GaitSpec {
        &self.spec
    }

    /// The cost settings.
    pub fn settings(&self) -> &CostSettings {
        &self.settings
    }

    /// The robot context.
    pub fn context(&self) -> &Arc<GaitContext> {
        &self.ctx
    }

    /// The constraints on the walk's transitions: from the stand through the first step, and
    /// from the closing step through the settle, every `WALK_CHECK_DT_S` (or the cycle's interval).
    fn walk_violations(&self, plan: GaitPlan, s: &mut EvalScratch) -> Violations {
        let plan = Arc::new(plan);
        let shift = shift_duration(&plan);
        let ik_failed = Violations {
            ik_failures: 1,
            bad_samples: 1,
            ..Default::default()
        };
        let Ok(mut m) = Walk::new(plan.clone(), 0.0, shift) else {
            return ik_failed;
        };
        if m.stop_at(WALK_CHECK_STEPS).is_err() {
            return ik_failed;
        }
        let end = m.end_time().unwrap_or(0.0);
        let start_end = shift + self.spec.single_support_s();
        let stop_start = shift + WALK_CHECK_STEPS as f64 * self.spec.step_period_s;
        let dt = WALK_CHECK_DT_S
            .max(self.spec.step_period_s / f64::from(self.settings.samples_per_step.max(1)));
        let span = |a: f64, b: f64| {
            let n = ((b - a) / dt).ceil().max(1.0) as usize;
            (0..=n).map(move |k| a + (b - a) * k as f64 / n as f64)
        };
        let times = span(0.0, start_end).chain(span(stop_start, end));
        constraints_at(&m, &self.settings, s, times)
    }
}

/// Scratch: built lazily from the first plan (they depend only on the robot).
pub struct GaitScratch(Option<EvalScratch>);

impl Problem for GaitProblem {
    type Scratch = GaitScratch;
    type Eval = Evaluation;

    fn dim(&self) -> usize {
        self.initial.len()
    }

    fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.lower, &self.upper)
    }

    fn initial(&self) -> &[f64] {
        &self.initial
    }

    fn scratch(&self) -> GaitScratch {
        GaitScratch(None)
    }

    fn evaluate(&self, x: &[f64], scratch: &mut GaitScratch) -> Evaluation {
        let Some(plan) = self.plan(x) else {
            let violations = Violations {
                ik_failures: 3,
                bad_samples: 3,
                ..Default::default()
            };
            return Evaluation {
                cost: PENALTY * (1.0 + violations.normalised()) * 10.0,
                feasible: false,
                violations,
                ..Default::default()
            };
        };
        let s = scratch.0.get_or_insert_with(|| EvalScratch::new(&plan));
        let mut e = evaluate(&plan, &self.settings, s, None);
        if e.feasible {
            let v = self.walk_violations(plan, s);
            if v.bad_samples > 0 || v.ik_failures > 0 {
                e.feasible = false;
                e.cost += PENALTY * (1.0 + v.normalised());
                e.violations = v;
            }
        }
        e
    }
}

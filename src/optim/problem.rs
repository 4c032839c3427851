//! The gait as an optimisation problem: the variables are the stance leg's joint angles at the
//! three key poses of a step; each candidate becomes key poses (swing leg repaired by inverse
//! kinematics), a spline gait, and a dense evaluation of the paper's cost and constraints.

use super::Problem;
use crate::gait::evaluate::{CostSettings, EvalScratch, Evaluation, PENALTY, Violations, evaluate};
use crate::gait::{GaitContext, GaitPlan, GaitSpec, KeyPoses};
use crate::model::Side;
use std::sync::Arc;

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
        params: &crate::params::Params,
        start: Option<KeyPoses>,
    ) -> Result<GaitProblem, crate::gait::GaitError> {
        let spec = params.gait.spec();
        let start = match start {
            Some(k) => k,
            None => KeyPoses::initial(&ctx, &spec)?,
        };
        Ok(GaitProblem::new(
            ctx,
            spec,
            params.cost.settings(),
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
}

/// Scratch: built lazily from the first plan (they depend only on the robot).
pub struct GaitScratch(Option<EvalScratch>);

impl Problem for GaitProblem {
    type Scratch = GaitScratch;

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
        evaluate(&plan, &self.settings, s, None)
    }
}

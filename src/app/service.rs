//! What the node's `/optimize_gait` does, without the node: it maps a request onto the parameters
//! (0 or false: keep the configured value), validates it, optimises, checks the result over a
//! whole walk (standing, start, steps, stop), and, with `apply`, hands back the plan to stream. An
//! infeasible gait is reported, never handed back.

use super::params::{ParamError, Params};
use super::pipeline::optimize;
use super::problem::GaitProblem;
use crate::gait::walker::{CHECK_STEPS, check_walk};
use crate::gait::{GaitContext, GaitPlan, GaitSpec, KeyPoses};
use crate::msgs::{OptimizeGaitRequest, OptimizeGaitResponse};
use crate::optim::Silent;
use std::sync::Arc;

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
}

impl ServiceOutcome {
    fn answer(response: OptimizeGaitResponse) -> Self {
        ServiceOutcome {
            response,
            apply: None,
        }
    }
}

/// The service's optimiser for one robot context: the configured parameters, and the last
/// feasible optimum, which a request with the same step parameters starts from.
pub struct GaitService {
    params: Params,
    ctx: Arc<GaitContext>,
    current: Option<(GaitSpec, KeyPoses)>,
}

impl GaitService {
    /// The service for the walker's robot context `ctx`, configured by `params`.
    pub fn new(params: Params, ctx: Arc<GaitContext>) -> GaitService {
        GaitService {
            params,
            ctx,
            current: None,
        }
    }

    /// Answer `r`.
    pub fn optimise(&mut self, r: &OptimizeGaitRequest) -> ServiceOutcome {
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
        let out = match optimize(&p, &problem, &mut Silent) {
            Ok(o) => o,
            Err(e) => return ServiceOutcome::answer(OptimizeGaitResponse::refused(e.to_string())),
        };
        let plan = Arc::new(out.plan);
        let e = &out.file.evaluation;
        let walk = check_walk(&plan, &p.cost, CHECK_STEPS);
        let feasible = e.feasible && walk.feasible;
        let mut response = OptimizeGaitResponse {
            success: true,
            message: String::new(),
            feasible,
            cost: e.cost,
            zmp_cost: e.zmp_cost,
            torque_cost: e.torque_cost,
            iterations: p.optimizer.iterations,
            evaluations: out.file.optimizer.evaluations,
            elapsed: out.file.optimizer.elapsed_s,
            seed: out.file.optimizer.seed,
            joint_names: self.ctx.robot.joint_names(),
            key_poses: plan.key_poses().poses.iter().flatten().copied().collect(),
        };
        if !feasible {
            response.message = if e.feasible {
                format!(
                    "the gait is feasible but its start or stop is not ({:?}); not applied",
                    walk.violations
                )
            } else {
                format!("no feasible gait found ({:?}); not applied", e.violations)
            };
            response.success = !r.apply;
            return ServiceOutcome::answer(response);
        }
        self.current = Some((spec, plan.key_poses().clone()));
        ServiceOutcome {
            response,
            apply: r.apply.then_some(plan),
        }
    }
}

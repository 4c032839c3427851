//! The optimiser behind the node's `/optimize_gait`: maps a request onto the parameters (0 or
//! false: keep the configured value), validates it, optimises on the worker thread, checks the
//! result over a whole walk (standing, start, steps, stop), and, with `apply`, hands the walker
//! the new gait. An infeasible gait is reported, never applied.

use super::optimize::optimize;
use re_gait::gait::walker::{CHECK_STEPS, check_walk};
use re_gait::gait::{GaitContext, GaitPlan, KeyPoses};
use re_gait::msgs::{OptimizeGaitRequest, OptimizeGaitResponse};
use re_gait::node::Optimised;
use re_gait::optim::{GaitProblem, Silent};
use re_gait::params::{ParamError, Params};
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

/// The service's optimiser for the walker's robot context `ctx`.
pub fn node_optimiser(
    params: Params,
    ctx: Arc<GaitContext>,
) -> impl FnMut(&OptimizeGaitRequest) -> Optimised + Send + 'static {
    let mut current: Option<(re_gait::gait::GaitSpec, KeyPoses)> = None;
    move |r: &OptimizeGaitRequest| {
        let p = match request_params(&params, r) {
            Ok(p) => p,
            Err(m) => return Optimised::answer(OptimizeGaitResponse::refused(m)),
        };
        let spec = p.gait.spec();
        let start = match &current {
            Some((s, k)) if *s == spec => k.clone(),
            _ => match KeyPoses::initial(&ctx, &spec) {
                Ok(k) => k,
                Err(e) => {
                    return Optimised::answer(OptimizeGaitResponse::refused(format!(
                        "no starting gait for these step parameters: {e}"
                    )));
                }
            },
        };
        let problem = GaitProblem::new(
            ctx.clone(),
            spec,
            p.cost.settings(),
            start,
            p.optimizer.search_radius_rad,
        );
        let out = match optimize(&p, &problem, &mut Silent) {
            Ok(o) => o,
            Err(e) => {
                return Optimised::answer(OptimizeGaitResponse::refused(format!("{e:#}")));
            }
        };
        let plan = Arc::new(out.plan);
        let e = &out.file.evaluation;
        let walk = check_walk(&plan, &p.cost.settings(), CHECK_STEPS);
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
            joint_names: ctx.robot.joint_names(),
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
            return Optimised::answer(response);
        }
        current = Some((spec, plan.key_poses().clone()));
        if !r.apply {
            return Optimised::answer(response);
        }
        let change: re_gait::node::WalkerChange = Box::new(move |w, t| {
            w.apply(plan_clone(&plan), true, t)
                .map_err(|e| e.to_string())
        });
        Optimised {
            response,
            apply: Some(change),
        }
    }
}

fn plan_clone(p: &Arc<GaitPlan>) -> Arc<GaitPlan> {
    Arc::clone(p)
}

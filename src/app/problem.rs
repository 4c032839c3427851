//! The gait as an optimisation problem: the variables are the stance leg's joint angles at the
//! three key poses of a step; each candidate becomes key poses (swing leg repaired by inverse
//! kinematics), a spline gait, and a dense evaluation of the paper's cost and constraints.
//!
//! The cost is the periodic gait's. The constraints are also checked, more coarsely, on the walk
//! from the stand and back (the weight shift, the first step, and every closing step a stop can
//! take with its settle), which interpolate between the gait's states and can break a bound the
//! cycle keeps; and every bound is kept [`SEARCH_MARGIN`] inside, so the optimum, pushed against
//! its active bounds at the sampled instants, still passes the node's check of the whole walk at
//! 1 kHz against the bounds themselves (without the margin a default run's best gait broke the
//! torque limit by 3e-7 N m between samples and was refused).
//!
//! The walk check is the costlier part of an evaluation and comes last: [`Problem::screen`] is
//! the cycle alone, [`Problem::confirm`] adds the walk for a candidate whose cycle is feasible,
//! and [`Problem::evaluate`] is both. The optimiser's run confirms only the candidates its
//! selection and its best need ([`crate::optim::evaluate_selected`]).

use super::params::Params;
use crate::gait::evaluate::{
    CostSettings, EvalScratch, Evaluation, PENALTY, Violations, constraints_at, evaluate,
    evaluate_step, steps_score_alike,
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

/// The closing steps of the stops the walk check samples, in the order it samples them.
///
/// A `/walk false` closes the walk with the first step whose toe-off is still ahead, never the
/// first step ([`Walk::next_stop_step`]): with step 1 if it comes before step 1's toe-off, else
/// with a later one. A stop with step `n` starts from the periodic gait's state at that toe-off
/// (the walk is the periodic gait from the first heel strike on) and settles over footprint `n`,
/// so it depends on `n` only through which foot stands (the parity of `n`) and a forward shift by
/// whole step lengths, which no constraint sees. Steps 1 (right foot standing) and 2 (left) are
/// therefore every stop a user can cause. Step 2 comes first: it is sampled in one pass with the
/// start, so a candidate refused there keeps the penalty that pass gives.
const STOP_STEPS: [i64; 2] = [2, 1];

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
    half_cycle: bool,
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
        let half_cycle = ctx.mirror.limits_mirrored(&ctx.robot)
            && GaitPlan::new(ctx.clone(), spec, start.clone()).is_ok_and(|plan| {
                steps_score_alike(&plan, &settings, &mut EvalScratch::new(&plan))
            });
        GaitProblem {
            ctx,
            spec,
            settings,
            start,
            initial,
            lower,
            upper,
            names,
            half_cycle,
        }
    }

    /// Whether a candidate's cycle is scored over its first step only: the robot is mirror
    /// symmetric (its joint limits mirror their partners' and the starting gait's two steps
    /// score alike, [`steps_score_alike`]), so the second step, the first's mirror image, scores
    /// the same and is not sampled ([`evaluate_step`]). The answer's and the node's checks still
    /// sample the whole cycle and walk.
    pub fn half_cycle(&self) -> bool {
        self.half_cycle
    }

    /// The complete evaluation of `x` over the whole cycle (both steps, whatever
    /// [`GaitProblem::half_cycle`] says) and the walk's transitions.
    pub fn evaluate_whole(&self, x: &[f64]) -> Evaluation {
        let Some(plan) = self.plan(x) else {
            return unrepairable();
        };
        let mut s = EvalScratch::new(&plan);
        let e = evaluate(&plan, &self.settings, &mut s, None);
        self.with_walk(e, plan, &mut s)
    }

    /// The cycle's evaluation of `plan` as the search scores it (see [`GaitProblem::half_cycle`]).
    fn cycle(&self, plan: &GaitPlan, s: &mut EvalScratch) -> Evaluation {
        if self.half_cycle {
            evaluate_step(plan, &self.settings, s)
        } else {
            evaluate(plan, &self.settings, s, None)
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
    /// for each of [`STOP_STEPS`] from the closing step's toe-off through the settle, every
    /// `WALK_CHECK_DT_S` (or the cycle's interval); on a mirror-symmetric robot
    /// ([`GaitProblem::half_cycle`]) the first of them only, whose mirror image the other is.
    /// The first stop that breaks a constraint gives the violations; none: no violations.
    fn walk_violations(&self, plan: GaitPlan, s: &mut EvalScratch) -> Violations {
        let plan = Arc::new(plan);
        let shift = shift_duration(&plan);
        let ik_failed = Violations {
            ik_failures: 1,
            bad_samples: 1,
            ..Default::default()
        };
        let Ok(mut m) = Walk::new(plan, 0.0, shift) else {
            return ik_failed;
        };
        let start_end = shift + self.spec.single_support_s();
        let dt = WALK_CHECK_DT_S
            .max(self.spec.step_period_s / f64::from(self.settings.samples_per_step.max(1)));
        let span = |a: f64, b: f64| {
            let n = ((b - a) / dt).ceil().max(1.0) as usize;
            (0..=n).map(move |k| a + (b - a) * k as f64 / n as f64)
        };
        // On a mirror-symmetric robot the stop with step 1 is the mirror image of the stop with
        // step 2 (each starts from the periodic gait at its toe-off and settles into the stand,
        // itself symmetric), so one of them is every stop.
        let stops = if self.half_cycle {
            &STOP_STEPS[..1]
        } else {
            &STOP_STEPS[..]
        };
        for (k, &n) in stops.iter().enumerate() {
            if m.stop_at(n).is_err() {
                return ik_failed;
            }
            let stop_start = shift + n as f64 * self.spec.step_period_s;
            let stop = span(stop_start, m.end_time().unwrap_or(0.0));
            let start = (k == 0).then(|| span(0.0, start_end)).into_iter().flatten();
            let v = constraints_at(&m, &self.settings, s, start.chain(stop));
            if v.bad_samples > 0 || v.ik_failures > 0 {
                return v;
            }
        }
        Violations::default()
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
            return unrepairable();
        };
        let s = scratch.0.get_or_insert_with(|| EvalScratch::new(&plan));
        let e = self.cycle(&plan, s);
        self.with_walk(e, plan, s)
    }

    /// The cycle alone: the cost and the cycle's constraints, not the walk's.
    fn screen(&self, x: &[f64], scratch: &mut GaitScratch) -> Evaluation {
        let Some(plan) = self.plan(x) else {
            return unrepairable();
        };
        let s = scratch.0.get_or_insert_with(|| EvalScratch::new(&plan));
        self.cycle(&plan, s)
    }

    /// The walk's start and stops, for a candidate whose cycle is feasible.
    fn confirm(&self, x: &[f64], e: Evaluation, scratch: &mut GaitScratch) -> Evaluation {
        if !e.feasible {
            return e;
        }
        let Some(plan) = self.plan(x) else {
            return unrepairable();
        };
        let s = scratch.0.get_or_insert_with(|| EvalScratch::new(&plan));
        self.with_walk(e, plan, s)
    }
}

/// The evaluation of a candidate whose key poses cannot be repaired.
fn unrepairable() -> Evaluation {
    let violations = Violations {
        ik_failures: 3,
        bad_samples: 3,
        ..Default::default()
    };
    Evaluation {
        cost: PENALTY * (1.0 + violations.normalised()) * 10.0,
        feasible: false,
        violations,
        ..Default::default()
    }
}

impl GaitProblem {
    /// `e`, the cycle's evaluation of `plan`, with the walk's transitions checked when the
    /// cycle is feasible: a transition that breaks a constraint refuses the candidate.
    fn with_walk(&self, mut e: Evaluation, plan: GaitPlan, s: &mut EvalScratch) -> Evaluation {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::pipeline::{context_for, embedded_urdf, optimize};
    use crate::gait::evaluate::{SampleRecord, record};
    use crate::gait::walker::{CHECK_STEPS, check_walk, check_walk_stops};
    use crate::model::Robot;
    use crate::optim::Silent;

    /// A feasible gait of the embedded robot (a short seeded run) and its problem's settings.
    fn feasible_gait() -> (Params, Arc<GaitPlan>) {
        let mut params = Params::default();
        params.optimizer.iterations = 10;
        params.optimizer.threads = 1;
        params.optimizer.seed = 3;
        let ctx = context_for(&params).expect("the embedded robot");
        let problem = GaitProblem::from_params(ctx, &params, None).expect("problem");
        let out = optimize(&params, &problem, &mut Silent).expect("run");
        assert!(out.file.evaluation.feasible, "{:?}", out.file.evaluation);
        (params, Arc::new(out.plan))
    }

    /// The walk of `plan` closing with step `n`, sampled at 1 kHz from just after that step's
    /// toe-off (the instant itself is a phase boundary, which rounding puts on either side) to
    /// the stand.
    fn stop_records(plan: &Arc<GaitPlan>, settings: &CostSettings, n: i64) -> Vec<SampleRecord> {
        let shift = shift_duration(plan);
        let mut m = Walk::new(plan.clone(), 0.0, shift).expect("start");
        m.stop_at(n).expect("stop");
        let from = shift + n as f64 * plan.spec().step_period_s + 0.5e-3;
        let count = ((m.end_time().expect("end") - from) / 1e-3) as usize + 1;
        record(&m, settings, from, count, 1e-3).1
    }

    /// The lowest angle or servo command of joint `j` over `records`.
    fn lowest(records: &[SampleRecord], j: usize) -> f64 {
        records
            .iter()
            .map(|r| r.sample.q[j].min(r.command[j]))
            .fold(f64::INFINITY, f64::min)
    }

    /// The embedded robot with the lower limit of `joint` set to `lower`.
    fn with_lower_limit(joint: &str, lower: f64) -> Robot {
        let text = embedded_urdf("robo_erectus").expect("embedded");
        let at = text
            .find(&format!("<joint name=\"{joint}\""))
            .expect("the joint");
        let limit = at + text[at..].find("lower=\"").expect("its limit") + "lower=\"".len();
        let end = limit + text[limit..].find('"').expect("closing quote");
        let urdf = format!("{}{lower}{}", &text[..limit], &text[end..]);
        Robot::from_urdf_str(&urdf).expect("the edited URDF")
    }

    /// A stop of either parity is checked: a robot whose left ankle may not pitch as far down as
    /// the stop with step 1 takes it (the left sole lands beside the standing right foot there)
    /// but as far as everything else goes (the cycle, the start, the stop with step 2): that
    /// stop alone breaks the bound, and the candidate is refused.
    #[test]
    fn a_stop_with_step_1_that_breaks_a_bound_refuses_the_candidate() {
        let (params, plan) = feasible_gait();
        let ctx = plan.context().clone();
        let j = ctx
            .robot
            .joint_names()
            .iter()
            .position(|n| n == "left_ankle_pitch")
            .expect("left_ankle_pitch");
        let settings = CostSettings {
            constraint_margin: SEARCH_MARGIN,
            ..params.cost
        };
        let spec = *plan.spec();
        let dt = 1e-3;
        let cycle = record(
            &*plan,
            &settings,
            0.0,
            (2.0 * spec.step_period_s / dt) as usize,
            dt,
        )
        .1;
        let walk = Walk::new(plan.clone(), 0.0, shift_duration(&plan)).expect("start");
        let start_end = shift_duration(&plan) + spec.single_support_s();
        let start = record(&walk, &settings, 0.0, (start_end / dt) as usize + 1, dt).1;
        let elsewhere = lowest(&cycle, j)
            .min(lowest(&start, j))
            .min(lowest(&stop_records(&plan, &settings, 2), j));
        let in_stop_1 = lowest(&stop_records(&plan, &settings, 1), j);
        assert!(
            in_stop_1 < elsewhere - 0.02,
            "the stop with step 1 takes left_ankle_pitch to {in_stop_1} rad, not clearly below \
             {elsewhere} rad elsewhere: choose another joint for this test"
        );
        let bound = 0.5 * (in_stop_1 + elsewhere);
        let robot = Arc::new(with_lower_limit("left_ankle_pitch", bound));
        let strict = Arc::new(
            GaitContext::standing(
                robot.clone(),
                &params.roles(&robot),
                params.stand.pelvis_drop_m,
            )
            .expect("context"),
        );
        let problem = |ctx: &Arc<GaitContext>| {
            GaitProblem::new(
                ctx.clone(),
                spec,
                params.cost,
                plan.key_poses().clone(),
                params.optimizer.search_radius_rad,
            )
        };
        let (normal, tight) = (problem(&ctx), problem(&strict));
        let mut scratch = normal.scratch();
        let accepted = normal.evaluate(normal.initial(), &mut scratch);
        assert!(accepted.feasible, "{accepted:?}");

        // The cycle, the start and the stop with step 2 keep the tighter bound ...
        let tight_plan = Arc::new(tight.plan(tight.initial()).expect("plan"));
        let mut s = EvalScratch::new(&tight_plan);
        let cycle = evaluate(&tight_plan, &settings, &mut s, None);
        assert!(cycle.feasible, "{cycle:?}");
        let mut m = Walk::new(tight_plan.clone(), 0.0, shift_duration(&tight_plan)).expect("walk");
        m.stop_at(2).expect("stop");
        let end = m.end_time().expect("end");
        let stop_2_start = shift_duration(&tight_plan) + 2.0 * spec.step_period_s;
        let times = (0..=(start_end / dt) as usize)
            .map(|k| k as f64 * dt)
            .chain(
                (0..=((end - stop_2_start) / dt) as usize).map(|k| stop_2_start + k as f64 * dt),
            );
        let v = constraints_at(&m, &settings, &mut s, times);
        assert_eq!(v.bad_samples, 0, "{v:?}");

        // ... so only the stop with step 1 refuses the candidate, by that joint's bound.
        let mut scratch = tight.scratch();
        let refused = tight.evaluate(tight.initial(), &mut scratch);
        assert!(!refused.feasible, "{refused:?}");
        assert!(refused.violations.joint_position_rad > 0.0, "{refused:?}");
        assert!(refused.cost >= PENALTY, "{}", refused.cost);

        // The node's check before it accepts a gait (1 kHz, the whole walk) refuses it too: the
        // single stop after CHECK_STEPS would have let it through.
        let one_stop = check_walk(&tight_plan, &params.cost, CHECK_STEPS);
        assert_eq!(one_stop.violations.joint_position_rad, 0.0, "{one_stop:?}");
        let all = check_walk_stops(&tight_plan, &params.cost);
        assert!(!all.feasible, "{all:?}");
        assert!(all.violations.joint_position_rad > 0.0, "{all:?}");
    }

    /// Screening then confirming a candidate is its whole evaluation, bit for bit: for a
    /// feasible one (the walk is checked) and for one whose cycle breaks a bound (nothing to
    /// confirm).
    #[test]
    fn screen_then_confirm_is_the_whole_evaluation() {
        let (params, plan) = feasible_gait();
        let ctx = plan.context().clone();
        let problem = GaitProblem::new(
            ctx,
            *plan.spec(),
            params.cost,
            plan.key_poses().clone(),
            params.optimizer.search_radius_rad,
        );
        let mut s = problem.scratch();
        let good = problem.initial().to_vec();
        let whole = problem.evaluate(&good, &mut s);
        assert!(whole.feasible, "{whole:?}");
        let screened = problem.screen(&good, &mut s);
        assert_eq!(problem.confirm(&good, screened, &mut s), whole);
        let start = GaitProblem::from_params(plan.context().clone(), &params, None).expect("p");
        let bad = start.initial().to_vec();
        let whole = start.evaluate(&bad, &mut s);
        assert!(
            !whole.feasible,
            "the physically reasoned start breaks the torque bound"
        );
        let screened = start.screen(&bad, &mut s);
        assert_eq!(screened, whole);
        assert_eq!(start.confirm(&bad, screened, &mut s), whole);
    }

    /// The embedded robot with the text `from` replaced by `to` in the first place after `after`.
    fn edited(after: &str, from: &str, to: &str) -> Arc<GaitContext> {
        let text = embedded_urdf("robo_erectus").expect("embedded");
        let at = text.find(after).expect("the anchor");
        let at = at + text[at..].find(from).expect("the text to edit");
        let urdf = format!("{}{to}{}", &text[..at], &text[at + from.len()..]);
        let robot = Arc::new(Robot::from_urdf_str(&urdf).expect("the edited URDF"));
        let params = Params::default();
        let ctx = GaitContext::standing(
            robot.clone(),
            &params.roles(&robot),
            params.stand.pelvis_drop_m,
        );
        Arc::new(ctx.expect("context"))
    }

    /// The search scores a cycle over its first step exactly when the robot is mirror symmetric,
    /// and then gives what the whole cycle gives: on the embedded robot, for a feasible gait and
    /// 20 candidates around it (up to 0.05 rad off in every variable; feasible and not), the
    /// cost and feasibility equal the whole cycle's to 1e-9, the extremes to 1e-8. A robot with
    /// one shank heavier, or with one joint's limit not its partner's, is scored over the whole
    /// cycle.
    #[test]
    fn the_cycle_is_scored_over_one_step_only_for_a_mirror_symmetric_robot() {
        use rand::{RngExt, SeedableRng};
        let (params, plan) = feasible_gait();
        let problem = GaitProblem::new(
            plan.context().clone(),
            *plan.spec(),
            params.cost,
            plan.key_poses().clone(),
            params.optimizer.search_radius_rad,
        );
        assert!(problem.half_cycle());
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let mut xs = vec![problem.initial().to_vec()];
        for k in 0..20 {
            let spread = 0.05 * f64::from(k + 1) / 20.0;
            let x = problem
                .initial()
                .iter()
                .map(|&v| v + rng.random_range(-spread..=spread));
            xs.push(x.collect());
        }
        let mut s = problem.scratch();
        let near = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * a.abs().max(b.abs()).max(1e-9);
        let close = |a, b| near(a, b, 1e-9);
        // The extremes are single samples, whose rounding the second differences of the joint
        // motion amplify (to about 1e-9 on a wild candidate).
        let extreme = |a, b| near(a, b, 1e-8);
        let (mut feasible, mut compared) = (0, 0);
        for x in &xs {
            let half = problem.screen(x, &mut s);
            let Some(plan) = problem.plan(x) else {
                assert!(!half.feasible);
                continue;
            };
            compared += 1;
            let whole = evaluate(
                &plan,
                problem.settings(),
                &mut EvalScratch::new(&plan),
                None,
            );
            assert_eq!(half.samples * 2, whole.samples);
            assert_eq!(half.feasible, whole.feasible, "{half:?}\n{whole:?}");
            assert!(
                close(half.cost, whole.cost),
                "{} vs {}",
                half.cost,
                whole.cost
            );
            assert!(
                extreme(half.min_margin_m, whole.min_margin_m),
                "{half:?}\n{whole:?}"
            );
            assert!(extreme(half.max_torque_nm, whole.max_torque_nm));
            assert!(extreme(half.max_velocity_ratio, whole.max_velocity_ratio));
            assert_eq!(
                half.violations.bad_samples * 2,
                whole.violations.bad_samples
            );
            feasible += usize::from(whole.feasible);
        }
        assert!(compared >= 15, "only {compared} candidates repairable");
        assert!(
            feasible > 0 && feasible < compared,
            "{feasible} of {compared} feasible: both kinds must be compared"
        );

        let heavier = edited(
            "<link name=\"left_shank\">",
            "<mass value=\"0.16\"/>",
            "<mass value=\"0.18\"/>",
        );
        let p = GaitProblem::from_params(heavier, &params, None).expect("problem");
        assert!(!p.half_cycle(), "one shank 20 g heavier");
        let wider = edited(
            "<joint name=\"left_knee\"",
            "upper=\"2.3\"",
            "upper=\"2.4\"",
        );
        assert!(!wider.mirror.limits_mirrored(&wider.robot));
        let p = GaitProblem::from_params(wider, &params, None).expect("problem");
        assert!(!p.half_cycle(), "one knee's range wider");
    }

    /// The claim behind checking one stop on a mirror-symmetric robot: the stop with step 1 is
    /// the stop with step 2 mirrored, sample for sample (angles and torques of mirror partners,
    /// the ZMP margin, the base's sideways position about the middle of the stand).
    #[test]
    fn on_a_symmetric_robot_the_stops_with_steps_1_and_2_are_mirror_images() {
        let (params, plan) = feasible_gait();
        let ctx = plan.context().clone();
        let a = stop_records(&plan, &params.cost, 1);
        let b = stop_records(&plan, &params.cost, 2);
        assert_eq!(a.len(), b.len());
        let mid_y = 0.5 * (ctx.stand.soles[0].pos.y + ctx.stand.soles[1].pos.y);
        let mut worst: f64 = 0.0;
        for (x, y) in a.iter().zip(&b) {
            let (q, tau) = (
                ctx.mirror.mirrored(&x.sample.q),
                ctx.mirror.mirrored(&x.tau),
            );
            for (u, v) in q.iter().zip(&y.sample.q).chain(tau.iter().zip(&y.tau)) {
                worst = worst.max((u - v).abs());
            }
            worst = worst.max((x.margin - y.margin).abs());
            let (ya, yb) = (x.sample.base.pose.pos.y, y.sample.base.pose.pos.y);
            worst = worst.max(((ya - mid_y) + (yb - mid_y)).abs());
        }
        assert!(worst < 1e-6, "stop with step 1 vs step 2 mirrored: {worst}");
    }

    /// The claim behind [`STOP_STEPS`]: the stops with steps 3 and 4 are those with steps 1 and 2
    /// moved forward by two step lengths, sample for sample (angles, speeds, torques, ZMP margin).
    #[test]
    fn stops_two_steps_apart_are_the_same_motion() {
        let (params, plan) = feasible_gait();
        let two_steps = 2.0 * plan.spec().step_length_m;
        for n in [1, 2] {
            let a = stop_records(&plan, &params.cost, n);
            let b = stop_records(&plan, &params.cost, n + 2);
            assert_eq!(a.len(), b.len());
            let mut worst: f64 = 0.0;
            for (x, y) in a.iter().zip(&b) {
                let pairs = x.sample.q.iter().zip(&y.sample.q);
                let pairs = pairs.chain(x.sample.qd.iter().zip(&y.sample.qd));
                let pairs = pairs.chain(x.tau.iter().zip(&y.tau));
                for (u, v) in pairs {
                    worst = worst.max((u - v).abs());
                }
                worst = worst.max((x.margin - y.margin).abs());
                let dx = y.sample.base.pose.pos.x - x.sample.base.pose.pos.x;
                worst = worst.max((dx - two_steps).abs());
            }
            assert!(worst < 1e-6, "stop with step {n} vs {}: {worst}", n + 2);
        }
    }
}

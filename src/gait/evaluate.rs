//! Scoring a gait: the paper's cost (eq. 12) and constraints (GC1, GC2, VC, torque, FC1, FC2, ZC)
//! evaluated densely over one cycle (both steps).
//!
//! Per sample the motion gives the contact wrench it needs (FC1, from floating-base Newton-Euler),
//! the ZMP from that wrench, and the joint torques with the wrench applied at the stance sole, or
//! split between both soles in double support (FC2) by the weighted minimum-norm rule of
//! [`crate::model::split_weighted`]: the load moves from one foot to the other as the desired ZMP
//! does (see [`load_share`]), so the foot that lifts off is unloaded when it leaves, the foot that
//! lands starts unloaded, and the joint torques stay continuous through every phase change. The
//! torques scored and limited are the actuators': the rigid-body torque plus the servo rotors'
//! reflected inertia, and the servo command for each angle (see [`super::actuator`]) must stay inside
//! the joint limits as the angle itself must.
//!
//! The cost is `beta_f * zmp_cost + (1 - beta_f) * torque_cost`, each the mean over samples of a
//! normalised term: `zmp_cost = 1/2 |p_zmp - p_d|^2 / zmp_scale^2` (`p_d` the middle line of the
//! support region: the stance sole's centre in single support, moving from the rear sole's centre to
//! the front sole's in double support) and `torque_cost = mean_j (tau_j / torque_scale)^2`. The
//! paper sums signed torques, which cancel; we square them. The scales are fixed settings, so costs
//! compare across runs. An infeasible gait costs `PENALTY * (1 + violation)` more, so every
//! feasible gait ranks above every infeasible one and less violation ranks above more.

use super::actuator::ServoModel;
use super::context::GaitContext;
use super::plan::GaitPlan;
use super::sampling::{GaitSample, SampleScratch};
use super::setpoint::Phase;
use super::walk::Walk;
use crate::model::{
    ExternalWrench, GRAVITY, IkError, JointState, Side, Wrench, contact::at_point, split_weighted,
    zmp_from_wrench,
};
use nalgebra::{Point2, Point3};
use std::sync::Arc;

/// Anything that gives full kinematic samples of a robot's motion over time.
pub trait Sampler {
    /// The robot context.
    fn context(&self) -> &Arc<GaitContext>;
    /// The sample at time `t`.
    fn sample_at(&self, t: f64, out: &mut GaitSample, s: &mut SampleScratch)
    -> Result<(), IkError>;
}

impl Sampler for GaitPlan {
    fn context(&self) -> &Arc<GaitContext> {
        GaitPlan::context(self)
    }
    fn sample_at(
        &self,
        t: f64,
        out: &mut GaitSample,
        s: &mut SampleScratch,
    ) -> Result<(), IkError> {
        self.sample(t, out, s)
    }
}

impl Sampler for Walk {
    fn context(&self) -> &Arc<GaitContext> {
        self.plan().context()
    }
    fn sample_at(
        &self,
        t: f64,
        out: &mut GaitSample,
        s: &mut SampleScratch,
    ) -> Result<(), IkError> {
        self.sample(t, out, s)
    }
}

/// Added to the cost of an infeasible gait, times (1 + its normalised violation).
pub const PENALTY: f64 = 1e3;

/// Which balance the ZMP constraint and cost check.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Balance {
    /// The ZMP in the full support polygon (x and y).
    Full,
    /// Only the forward (x) extent, as in the paper's planar model.
    Sagittal,
}

/// How a gait is scored: the cost of eq. (12), the balance constraint and the servo model. Its
/// serde form is the `cost:` section of the params file and of `gait.yaml`; every field has a
/// default ([`CostSettings::default`], the product's settings), unknown keys are errors, and the
/// bounds are checked by the params' validator.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CostSettings {
    /// beta_f, the ZMP weight in [0, 1]; the torque weight is 1 - beta_f.
    pub zmp_weight: f64,
    /// ZMP deviation that costs 1/2, m, in (0, 1].
    pub zmp_scale_m: f64,
    /// Joint torque that costs 1, N m, in (0, 100].
    pub torque_scale_nm: f64,
    /// Samples per step, in [5, 10000] (the paper's s_n = 10 per gait is 5 per step).
    pub samples_per_step: u32,
    /// The ZMP must stay this far inside the support polygon, m, in [0, 0.05].
    pub min_zmp_margin_m: f64,
    /// `full` (x and y) or `sagittal` (x only, the paper's planar model).
    pub balance: Balance,
    /// The servos' proportional band: angle error at stall torque, rad, in [0, 0.35]; 0 turns the
    /// servo model off (see [`super::actuator`]): commands are then the planned angles.
    pub servo_stall_error_rad: f64,
    /// Rotor inertia reflected to each joint, kg m^2, in [0, 1]: actuator torques are the
    /// rigid-body torques plus this times the joint acceleration.
    pub rotor_inertia_kg_m2: f64,
    /// Largest tilt of the pelvis (the URDF root) from upright, rad, in [0.01, pi]: the angle
    /// between its z axis and the vertical (the torso sits on the pelvis).
    pub max_pelvis_tilt_rad: f64,
    /// Torque reserve: the planned actuator torque of every joint stays within this share of its
    /// URDF effort, in [0.3, 1], leaving the rest to feedback (the node's stabiliser). 1: the
    /// whole effort may be planned.
    pub max_effort_fraction: f64,
    /// Keep this fraction inside the torque, speed and tilt bounds (and `fraction x 10 mm` more
    /// ZMP margin), in [0, 0.1): the optimiser's setting, so that the whole walk, checked at
    /// 1 kHz against the bounds themselves, passes where the search sampled more coarsely. Not a
    /// parameter: the optimisation problem sets it.
    #[serde(skip)]
    pub constraint_margin: f64,
}

impl Default for CostSettings {
    fn default() -> Self {
        let servo = ServoModel::default();
        CostSettings {
            zmp_weight: 0.5,
            zmp_scale_m: 0.01,
            torque_scale_nm: 1.0,
            samples_per_step: 100,
            min_zmp_margin_m: 0.005,
            balance: Balance::Full,
            servo_stall_error_rad: servo.stall_error_rad,
            rotor_inertia_kg_m2: servo.rotor_inertia_kg_m2,
            max_pelvis_tilt_rad: 10f64.to_radians(),
            max_effort_fraction: 1.0,
            constraint_margin: 0.0,
        }
    }
}

impl CostSettings {
    /// The servo model these settings describe.
    pub fn servo(&self) -> ServoModel {
        ServoModel {
            stall_error_rad: self.servo_stall_error_rad,
            rotor_inertia_kg_m2: self.rotor_inertia_kg_m2,
        }
    }
}

/// The ZMP margin that `constraint_margin = 1` would add, m.
const ZMP_MARGIN_UNIT_M: f64 = 0.01;

/// How far a gait breaks each constraint, as the mean over samples of the amount beyond the
/// bound (in the unit named), and the count of samples that break any.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Violations {
    /// GC2: joint positions, or the servo commands for them, beyond the URDF limits, rad.
    pub joint_position_rad: f64,
    /// VC: joint speeds beyond the URDF limits, rad/s.
    pub joint_velocity_rad_s: f64,
    /// Torques beyond the URDF effort limits, N m.
    pub torque_nm: f64,
    /// ZC: ZMP closer to the polygon edge than the margin (or outside), m.
    pub zmp_m: f64,
    /// GC1: swing sole below the floor, m.
    pub swing_below_floor_m: f64,
    /// GC1: feet overlapping sideways, m.
    pub feet_overlap_m: f64,
    /// FC1/FC2: a foot that would have to pull on the floor, N.
    pub pulling_force_n: f64,
    /// GC: the pelvis (and the torso above it) leaning beyond the allowed tilt, rad.
    #[serde(default)]
    pub pelvis_tilt_rad: f64,
    /// Samples where leg inverse kinematics failed.
    pub ik_failures: u32,
    /// Samples with a value that is not a finite number (an angle, rate, torque, the ZMP or the
    /// tilt): such a sample proves nothing, so it breaks the constraints. Comparisons and `max`
    /// would let a NaN pass as within bounds.
    #[serde(default)]
    pub non_finite_samples: u32,
    /// Samples breaking any constraint.
    pub bad_samples: u32,
}

impl Violations {
    /// One number: the sum of the violations, each over its natural scale.
    pub fn normalised(&self) -> f64 {
        self.joint_position_rad / 0.01
            + self.joint_velocity_rad_s / 0.1
            + self.torque_nm / 0.1
            + self.zmp_m / 0.001
            + self.swing_below_floor_m / 0.001
            + self.feet_overlap_m / 0.001
            + self.pulling_force_n / 1.0
            + self.pelvis_tilt_rad / 0.01
            + f64::from(self.ik_failures)
            + f64::from(self.non_finite_samples)
    }
}

/// The score of one gait.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Evaluation {
    /// What the optimiser minimises.
    pub cost: f64,
    /// Every constraint met at every sample.
    pub feasible: bool,
    /// Mean normalised ZMP deviation.
    pub zmp_cost: f64,
    /// Mean normalised squared torque.
    pub torque_cost: f64,
    /// The constraint violations.
    pub violations: Violations,
    /// Smallest ZMP margin over the samples, m.
    pub min_margin_m: f64,
    /// Largest absolute joint torque, N m.
    pub max_torque_nm: f64,
    /// Largest joint speed as a fraction of its limit.
    pub max_velocity_ratio: f64,
    /// Samples evaluated.
    pub samples: u32,
}

/// One evaluated sample, for export and pictures.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleRecord {
    /// The kinematic sample.
    pub sample: GaitSample,
    /// ZMP on the floor, m.
    pub zmp: Point2<f64>,
    /// Desired ZMP, m.
    pub desired: Point2<f64>,
    /// Centre of mass, m.
    pub com: Point3<f64>,
    /// Actuator torques (rigid-body torque plus reflected rotor inertia), N m.
    pub tau: Vec<f64>,
    /// The servo commands: planned angle plus the servo model's give under `tau`, rad.
    pub command: Vec<f64>,
    /// ZMP margin, m.
    pub margin: f64,
    /// The support polygon's vertices.
    pub support: Vec<Point2<f64>>,
}

/// Per-thread buffers for evaluation.
#[derive(Clone, Debug)]
pub struct EvalScratch {
    sample: GaitSample,
    sampling: SampleScratch,
    tau: Vec<f64>,
    last: SampleDiagnostics,
}

/// What the last evaluated sample showed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SampleDiagnostics {
    /// ZMP on the floor, m.
    pub zmp: [f64; 2],
    /// Desired ZMP, m.
    pub desired: [f64; 2],
    /// Centre of mass, m.
    pub com: [f64; 3],
    /// Signed ZMP margin, m.
    pub margin: f64,
}

impl EvalScratch {
    /// The last sample and its diagnostics.
    pub fn last(&self) -> (&GaitSample, &SampleDiagnostics) {
        (&self.sample, &self.last)
    }

    /// The last sample's actuator torques, N m.
    pub fn torques(&self) -> &[f64] {
        &self.tau
    }
}

/// Evaluate one sample of `src` at `t` into the scratch (no allocation); false when the
/// kinematics failed there.
pub fn diagnose(
    src: &dyn Sampler,
    settings: &CostSettings,
    scratch: &mut EvalScratch,
    t: f64,
) -> bool {
    let mut tot = Totals {
        min_margin: f64::INFINITY,
        ..Default::default()
    };
    evaluate_sample(src, settings, scratch, t, &mut tot, None);
    tot.v.ik_failures == 0
}

impl EvalScratch {
    /// Buffers for a robot.
    pub fn for_context(ctx: &GaitContext) -> Self {
        let dof = ctx.robot.dof();
        Self {
            sample: GaitSample::new(dof),
            sampling: SampleScratch::new(ctx),
            tau: vec![0.0; dof],
            last: SampleDiagnostics::default(),
        }
    }

    /// Buffers for `plan`'s robot.
    pub fn new(plan: &GaitPlan) -> Self {
        Self::for_context(plan.context())
    }
}

#[derive(Default)]
struct Totals {
    zmp: f64,
    torque: f64,
    v: Violations,
    min_margin: f64,
    max_torque: f64,
    max_vel: f64,
    n: u32,
}

/// Evaluate `plan` over one cycle at `settings.samples_per_step` samples per step, optionally
/// keeping every sample.
pub fn evaluate(
    plan: &GaitPlan,
    settings: &CostSettings,
    scratch: &mut EvalScratch,
    record: Option<&mut Vec<SampleRecord>>,
) -> Evaluation {
    let n = settings.samples_per_step.max(1) as usize;
    let tot = sum_samples(plan, settings, scratch, 0..2 * n, record);
    finish(tot, settings)
}

/// Evaluate `plan` over its first step only (`settings.samples_per_step` samples). For a robot
/// whose second step is the mirror image of its first in everything the cost and constraints see
/// ([`steps_score_alike`]), this is [`evaluate`] at half the work: every sample of step 1 scores
/// as its mirror sample of step 0 does, so the means, the bounds' excesses and the extremes are
/// those of the whole cycle (to rounding), and only `samples` is halved.
pub fn evaluate_step(
    plan: &GaitPlan,
    settings: &CostSettings,
    scratch: &mut EvalScratch,
) -> Evaluation {
    let n = settings.samples_per_step.max(1) as usize;
    let tot = sum_samples(plan, settings, scratch, 0..n, None);
    finish(tot, settings)
}

/// Whether the two steps of `plan`'s cycle score alike: each step's evaluation on its own
/// ([`evaluate`]'s sums over its samples) gives the same cost terms, violations, counts and
/// extremes to a relative `1e-7` (rounding, amplified by the second differences of the joint
/// motion, leaves about `1e-9`; a 20 g asymmetry of a 4.6 kg robot moves them by `1e-3`). True for a mirror-symmetric robot (masses, inertias, joint
/// placements, feet and the standing pose mirror images, each joint's limits those of its
/// mirror partner), whose step 1 is by construction the mirror image of step 0; an asymmetry the
/// gait moves through shows here.
pub fn steps_score_alike(
    plan: &GaitPlan,
    settings: &CostSettings,
    scratch: &mut EvalScratch,
) -> bool {
    let n = settings.samples_per_step.max(1) as usize;
    let a = finish(sum_samples(plan, settings, scratch, 0..n, None), settings);
    let b = finish(
        sum_samples(plan, settings, scratch, n..2 * n, None),
        settings,
    );
    let close = |x: f64, y: f64| x == y || (x - y).abs() <= 1e-7 * x.abs().max(y.abs()).max(1e-9);
    let (va, vb) = (&a.violations, &b.violations);
    close(a.cost, b.cost)
        && a.feasible == b.feasible
        && close(a.zmp_cost, b.zmp_cost)
        && close(a.torque_cost, b.torque_cost)
        && close(va.normalised(), vb.normalised())
        && va.bad_samples == vb.bad_samples
        && close(a.min_margin_m, b.min_margin_m)
        && close(a.max_torque_nm, b.max_torque_nm)
        && close(a.max_velocity_ratio, b.max_velocity_ratio)
}

/// The sums over the cycle's samples `range` (sample `i` at `i T / samples_per_step`).
fn sum_samples(
    plan: &GaitPlan,
    settings: &CostSettings,
    scratch: &mut EvalScratch,
    range: std::ops::Range<usize>,
    mut record: Option<&mut Vec<SampleRecord>>,
) -> Totals {
    let period = plan.spec().step_period_s;
    let n = settings.samples_per_step.max(1) as usize;
    let mut tot = Totals {
        min_margin: f64::INFINITY,
        ..Default::default()
    };
    for i in range {
        let t = i as f64 * period / n as f64;
        evaluate_sample(plan, settings, scratch, t, &mut tot, record.as_deref_mut());
    }
    tot
}

/// Evaluate `plan` at `count` samples `dt` apart from time `t0`, keeping every sample (export).
pub fn record(
    plan: &dyn Sampler,
    settings: &CostSettings,
    t0: f64,
    count: usize,
    dt: f64,
) -> (Evaluation, Vec<SampleRecord>) {
    let mut scratch = EvalScratch::for_context(plan.context());
    let mut out = Vec::with_capacity(count);
    let mut tot = Totals {
        min_margin: f64::INFINITY,
        ..Default::default()
    };
    for i in 0..count {
        evaluate_sample(
            plan,
            settings,
            &mut scratch,
            t0 + i as f64 * dt,
            &mut tot,
            Some(&mut out),
        );
    }
    (finish(tot, settings), out)
}

/// The constraints alone (not the cost) of `src` at the times `times`: the mean violations and
/// the count of samples that break any, as in [`Evaluation::violations`].
pub fn constraints_at(
    src: &dyn Sampler,
    settings: &CostSettings,
    scratch: &mut EvalScratch,
    times: impl Iterator<Item = f64>,
) -> Violations {
    let mut tot = Totals {
        min_margin: f64::INFINITY,
        ..Default::default()
    };
    for t in times {
        evaluate_sample(src, settings, scratch, t, &mut tot, None);
    }
    finish(tot, settings).violations
}

fn finish(tot: Totals, settings: &CostSettings) -> Evaluation {
    let count = f64::from(tot.n.max(1));
    let mut v = tot.v;
    v.joint_position_rad /= count;
    v.joint_velocity_rad_s /= count;
    v.torque_nm /= count;
    v.zmp_m /= count;
    v.swing_below_floor_m /= count;
    v.feet_overlap_m /= count;
    v.pulling_force_n /= count;
    v.pelvis_tilt_rad /= count;
    let zmp_cost = tot.zmp / count;
    let torque_cost = tot.torque / count;
    let feasible =
        v.bad_samples == 0 && v.ik_failures == 0 && zmp_cost.is_finite() && torque_cost.is_finite();
    let mut cost = settings.zmp_weight * zmp_cost + (1.0 - settings.zmp_weight) * torque_cost;
    if !feasible {
        cost += PENALTY * (1.0 + v.normalised());
    }
    if !cost.is_finite() {
        cost = f64::MAX;
    }
    Evaluation {
        cost,
        feasible,
        zmp_cost,
        torque_cost,
        violations: v,
        min_margin_m: tot.min_margin,
        max_torque_nm: tot.max_torque,
        max_velocity_ratio: tot.max_vel,
        samples: tot.n,
    }
}

fn evaluate_sample(
    plan: &dyn Sampler,
    settings: &CostSettings,
    s: &mut EvalScratch,
    t: f64,
    tot: &mut Totals,
    record: Option<&mut Vec<SampleRecord>>,
) {
    let ctx = plan.context();
    let robot = &*ctx.robot;
    if plan.sample_at(t, &mut s.sample, &mut s.sampling).is_err() {
        tot.v.ik_failures += 1;
        tot.v.bad_samples += 1;
        return;
    }
    let smp = &s.sample;
    let ws = &mut s.sampling.ws;
    let total = robot.required_contact_wrench(
        ws,
        &smp.base,
        JointState::new(&smp.q, &smp.qd, &smp.qdd),
        GRAVITY,
        &mut s.tau,
    );
    let mut bad = false;
    let stance = smp.stance;
    let swing = stance.other();
    let feet = &ctx.feet;
    let double = smp.phase == Phase::DoubleStance;
    let contact: &[Side] = if double {
        &[Side::Left, Side::Right]
    } else if stance == Side::Left {
        &[Side::Left]
    } else {
        &[Side::Right]
    };
    let poly = feet.support_polygon(ws, contact);
    let stance_c = feet.get(stance).sole_center_world(ws);
    let swing_c = feet.get(swing).sole_center_world(ws);
    let desired = Point2::new(smp.desired_zmp[0], smp.desired_zmp[1]);
    let zmp = zmp_from_wrench(&total);
    let (zmp_pt, margin) = match zmp {
        Some(z) => (z, margin_of(&poly, &z, settings.balance)),
        None => {
            tot.v.pulling_force_n += (-total.force.z).max(0.0) + 1.0;
            bad = true;
            (desired, f64::NEG_INFINITY)
        }
    };
    let keep = 1.0 - settings.constraint_margin;
    let min_margin = settings.min_zmp_margin_m + settings.constraint_margin * ZMP_MARGIN_UNIT_M;
    if margin < min_margin {
        tot.v.zmp_m += (min_margin - margin).min(1.0);
        bad = true;
    }
    tot.min_margin = tot.min_margin.min(margin);
    let dx = zmp_pt.x - desired.x;
    let dy = if settings.balance == Balance::Full {
        zmp_pt.y - desired.y
    } else {
        0.0
    };
    tot.zmp += 0.5 * (dx * dx + dy * dy) / (settings.zmp_scale_m * settings.zmp_scale_m);

    // Joint torques with the contact wrench applied at the sole(s).
    let share = load_share(&stance_c, &swing_c, &desired);
    let support = Support {
        double,
        stance,
        stance_c: &stance_c,
        swing_c: &swing_c,
        share,
    };
    let ext = contact_wrenches(&total, &support, ctx, tot, &mut bad);
    // The state of `required_contact_wrench` above, now with the feet's wrenches.
    robot.rnea_same_motion(ws, &ext[..if double { 2 } else { 1 }], &mut s.tau);
    let tilt = smp.base.pose.rot[(2, 2)].clamp(-1.0, 1.0).acos();
    if tilt > settings.max_pelvis_tilt_rad * keep {
        tot.v.pelvis_tilt_rad += tilt - settings.max_pelvis_tilt_rad * keep;
        bad = true;
    }
    let mut tsum = 0.0;
    let servo = settings.servo();
    for (j, joint) in robot.joints().iter().enumerate() {
        let l = &joint.limits;
        s.tau[j] = servo.actuator_torque(s.tau[j], smp.qdd[j]);
        let (q, qd, tau) = (smp.q[j], smp.qd[j], s.tau[j]);
        let cmd = q + servo.offset(l.effort, tau);
        let over_q = (q - l.upper)
            .max(l.lower - q)
            .max(cmd - l.upper)
            .max(l.lower - cmd)
            .max(0.0);
        let over_v = (qd.abs() - l.velocity * keep).max(0.0);
        let over_t = (tau.abs() - l.effort * settings.max_effort_fraction * keep).max(0.0);
        if over_q > 0.0 || over_v > 0.0 || over_t > 0.0 {
            bad = true;
        }
        tot.v.joint_position_rad += over_q;
        tot.v.joint_velocity_rad_s += over_v;
        tot.v.torque_nm += over_t;
        tot.max_torque = tot.max_torque.max(tau.abs());
        tot.max_vel = tot.max_vel.max(qd.abs() / l.velocity);
        let r = tau / settings.torque_scale_nm;
        tsum += r * r;
    }
    tot.torque += tsum / robot.dof().max(1) as f64;
    if !double {
        bad |= swing_geometry(ctx, ws, stance, tot);
    }
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    let all_finite = finite(&smp.q)
        && finite(&smp.qd)
        && finite(&smp.qdd)
        && finite(&s.tau)
        && finite(&[zmp_pt.x, zmp_pt.y, desired.x, desired.y, tilt, tsum])
        && (margin.is_finite() || zmp.is_none());
    if !all_finite {
        tot.v.non_finite_samples += 1;
        bad = true;
    }
    if bad {
        tot.v.bad_samples += 1;
    }
    tot.n += 1;
    let com = robot.center_of_mass(ws);
    s.last = SampleDiagnostics {
        zmp: [zmp_pt.x, zmp_pt.y],
        desired: [desired.x, desired.y],
        com: [com.x, com.y, com.z],
        margin,
    };
    if let Some(rec) = record {
        rec.push(SampleRecord {
            sample: smp.clone(),
            zmp: zmp_pt,
            desired,
            com,
            tau: s.tau.clone(),
            command: {
                let mut c = vec![0.0; s.tau.len()];
                servo.commands(robot, &smp.q, &s.tau, &mut c);
                c
            },
            margin,
            support: poly.vertices().to_vec(),
        });
    }
}

/// Where a sample's contact wrench acts: the stance sole's centre, and in double support also the
/// other sole's, with the stance foot's share of the load.
struct Support<'a> {
    double: bool,
    stance: Side,
    stance_c: &'a Point3<f64>,
    swing_c: &'a Point3<f64>,
    share: f64,
}

/// The feet's wrenches (FC2); a foot that would have to pull on the floor adds its pull to the
/// violations and marks the sample bad.
fn contact_wrenches(
    total: &Wrench,
    support: &Support<'_>,
    ctx: &GaitContext,
    tot: &mut Totals,
    bad: &mut bool,
) -> [ExternalWrench; 2] {
    let &Support {
        double,
        stance,
        stance_c,
        swing_c,
        share,
    } = support;
    let stance_link = ctx.feet.get(stance).sole;
    let swing_link = ctx.feet.get(stance.other()).sole;
    if !double {
        let w = at_point(total, stance_c).about_origin();
        return [
            ExternalWrench {
                link: stance_link,
                wrench: w,
            },
            ExternalWrench {
                link: swing_link,
                wrench: Wrench::zero(),
            },
        ];
    }
    let [a, b] = split_weighted(total, stance_c, swing_c, share);
    for fw in [&a, &b] {
        if fw.wrench.force.z < 0.0 {
            tot.v.pulling_force_n += -fw.wrench.force.z;
            *bad = true;
        }
    }
    [
        ExternalWrench {
            link: stance_link,
            wrench: a.about_origin(),
        },
        ExternalWrench {
            link: swing_link,
            wrench: b.about_origin(),
        },
    ]
}

/// The other foot's share of the load in double support: where the desired ZMP lies on the way
/// from the stance sole's centre to the other sole's (0 at the stance centre, 1 at the other, 1/2
/// midway), through the quintic smoothstep so the share starts and ends with zero slope. The
/// desired ZMP moves that way in every double support (both feet standing: 1/2; a step's double
/// support: 0 to 1; the start and stop weight shifts: 1/2 to 0 and back).
pub fn load_share(stance_c: &Point3<f64>, other_c: &Point3<f64>, desired: &Point2<f64>) -> f64 {
    let (ax, ay) = (other_c.x - stance_c.x, other_c.y - stance_c.y);
    let len2 = ax * ax + ay * ay;
    if len2 < 1e-12 {
        return 0.5;
    }
    let u = ((desired.x - stance_c.x) * ax + (desired.y - stance_c.y) * ay) / len2;
    super::spline::smoother_step(u.clamp(0.0, 1.0))
}

/// Signed margin of the ZMP: to the polygon (full) or to its forward extent (sagittal).
fn margin_of(poly: &crate::model::ConvexPolygon, z: &Point2<f64>, balance: Balance) -> f64 {
    match balance {
        Balance::Full => poly.signed_distance(z),
        Balance::Sagittal => {
            let (lo, hi) = poly
                .vertices()
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                    (l.min(v.x), h.max(v.x))
                });
            (z.x - lo).min(hi - z.x)
        }
    }
}

/// GC1 in single support: the swing sole stays above the floor and clear of the stance foot.
fn swing_geometry(
    ctx: &GaitContext,
    ws: &crate::model::Workspace,
    stance: Side,
    tot: &mut Totals,
) -> bool {
    let sw = ctx.feet.get(stance.other()).corners_world(ws);
    let st = ctx.feet.get(stance).corners_world(ws);
    let mut bad = false;
    let low = sw.iter().map(|c| c.z).fold(f64::INFINITY, f64::min);
    if low < -1e-6 {
        tot.v.swing_below_floor_m += -low;
        bad = true;
    }
    let range = |c: &[Point3<f64>; 4], f: fn(&Point3<f64>) -> f64| {
        c.iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(v), h.max(v))
            })
    };
    let (sx, sy) = (range(&sw, |p| p.x), range(&sw, |p| p.y));
    let (tx, ty) = (range(&st, |p| p.x), range(&st, |p| p.y));
    let overlap_x = sx.1.min(tx.1) - sx.0.max(tx.0);
    let overlap_y = sy.1.min(ty.1) - sy.0.max(ty.0);
    if overlap_x > 0.0 && overlap_y > 0.0 {
        tot.v.feet_overlap_m += overlap_y;
        bad = true;
    }
    bad
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::{GaitSpec, KeyPoses};
    use crate::model::{Robot, RobotRoles};

    /// The default step's plan from its first guess, on the checked-in robot with servos 100
    /// times stronger and the fastest a URDF may give (so that the guess meets every bound).
    fn plan() -> GaitPlan {
        let urdf = include_str!("../../urdf/robo_erectus.urdf")
            .replace("effort=\"2.94\"", "effort=\"294\"")
            .replace("velocity=\"5.24\"", "velocity=\"100\"");
        let robot = Arc::new(Robot::from_urdf_str(&urdf).expect("the checked-in URDF"));
        let ctx =
            Arc::new(GaitContext::standing(robot, &RobotRoles::default(), 0.03).expect("stand"));
        let spec = GaitSpec::default();
        let key = KeyPoses::initial(&ctx, &spec).expect("first guess");
        GaitPlan::new(ctx, spec, key).expect("plan")
    }

    /// A plan whose samples carry a NaN desired ZMP from time `from` on: it reaches the cost, the
    /// feet's load split and so the joint torques, where `max(0.0)` and `<` would pass it.
    struct Poisoned {
        plan: GaitPlan,
        from: f64,
    }

    impl Sampler for Poisoned {
        fn context(&self) -> &Arc<GaitContext> {
            self.plan.context()
        }
        fn sample_at(
            &self,
            t: f64,
            out: &mut GaitSample,
            s: &mut SampleScratch,
        ) -> Result<(), IkError> {
            self.plan.sample(t, out, s)?;
            if t >= self.from {
                out.desired_zmp[1] = f64::NAN;
            }
            Ok(())
        }
    }

    /// Every bound but the joints' and the torques' wide open, no servo model.
    fn wide_open() -> CostSettings {
        CostSettings {
            min_zmp_margin_m: -1.0,
            max_pelvis_tilt_rad: std::f64::consts::PI,
            servo_stall_error_rad: 0.0,
            rotor_inertia_kg_m2: 0.0,
            ..CostSettings::default()
        }
    }

    /// With the bounds wide open a gait passes; a NaN in one sample must still make it infeasible
    /// (a NaN torque compared with its limit, or maxed with 0, would otherwise pass).
    #[test]
    fn a_non_finite_sample_is_never_feasible() {
        let settings = wide_open();
        let wide = plan();
        let (clean, _) = record(&wide, &settings, 0.0, 50, 0.01);
        assert!(clean.feasible, "{:?}", clean.violations);
        let poisoned = Poisoned {
            plan: wide,
            from: 0.25,
        };
        let (e, _) = record(&poisoned, &settings, 0.0, 50, 0.01);
        assert!(!e.feasible, "a NaN desired ZMP passed: {e:?}");
        assert_eq!(e.violations.non_finite_samples, 25, "{:?}", e.violations);
        assert!(e.cost.is_finite() && e.cost > PENALTY, "{}", e.cost);
    }

    /// The torque reserve: with every other bound wide open, the plan is feasible with the
    /// whole effort (294 N m here) and with a share above its largest torque; a share that
    /// puts the bound at half its largest torque makes it infeasible, the excess counted as
    /// the torque violation and nothing else.
    #[test]
    fn the_effort_fraction_bounds_the_planned_torque() {
        let wide = plan();
        let settings = wide_open();
        let mut scratch = EvalScratch::new(&wide);
        let full = evaluate(&wide, &settings, &mut scratch, None);
        assert!(full.feasible, "{:?}", full.violations);
        let peak = full.max_torque_nm;
        assert!(peak > 0.5 && peak < 294.0, "{peak}");
        let with = |fraction: f64| {
            let s = CostSettings {
                max_effort_fraction: fraction,
                ..settings
            };
            evaluate(&wide, &s, &mut EvalScratch::new(&wide), None)
        };
        let above = with(1.01 * peak / 294.0);
        assert!(above.feasible, "{:?}", above.violations);
        let half = with(0.5 * peak / 294.0);
        assert!(!half.feasible);
        assert!(half.violations.torque_nm > 0.0, "{:?}", half.violations);
        let others = Violations {
            torque_nm: 0.0,
            bad_samples: 0,
            ..half.violations
        };
        assert_eq!(
            others,
            Violations::default(),
            "only the torque: {:?}",
            half.violations
        );
    }
}

//! The walker: the pure state machine behind the servo stream. The node calls
//! [`Walker::update`] once per tick with the current time, then [`Walker::sample`] for that tick
//! and any look-ahead points; sampling never changes the state and never allocates.
//!
//! It starts standing. With a gait applied, a walk request starts a [`Walk`]: a weight shift,
//! a first step from beside the stance foot, the periodic gait. A stop request finishes the step
//! under way, takes one closing step that lands beside the stance foot, and settles into the stand
//! in the double support that follows. A new gait applied while walking takes effect through that
//! stop and a fresh start (both smooth), never in the middle of a step. Every gait is checked over
//! a whole walk (start, steps, stop) before it is accepted: an infeasible gait is never applied.

use super::context::GaitContext;
use super::evaluate::{CostSettings, EvalScratch, Evaluation, Sampler, diagnose, record};
use super::plan::GaitPlan;
use super::sampling::{GaitSample, SampleScratch};
use super::setpoint::{Landing, Phase, Setpoint};
use super::stabilise::Attitude;
use super::stand::StandPose;
use super::walk::{Stage, Walk};
use crate::model::{Feet, JointState, Robot, RobotRoles, Side, zmp_from_wrench};
use nalgebra::Point2;
use std::cell::RefCell;
use std::sync::Arc;

/// What the walker is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WalkState {
    /// Streaming the standing pose.
    Standing,
    /// Streaming a gait.
    Walking,
    /// Finishing the current step before standing.
    Stopping,
}

impl WalkState {
    /// Lower-case name for diagnostics.
    pub fn name(self) -> &'static str {
        match self {
            WalkState::Standing => "standing",
            WalkState::Walking => "walking",
            WalkState::Stopping => "stopping",
        }
    }
}

/// Why a request was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WalkError {
    /// There is no feasible gait to walk with yet.
    #[error("no gait to walk with: call /optimize_gait with apply = true first")]
    NoGait,
    /// The gait cannot be walked from and back to the stand.
    #[error("gait refused: {0}")]
    Infeasible(String),
    /// The gait belongs to another robot: another name, other joints or other limits.
    #[error("gait refused: it was built for another robot ({0})")]
    Mismatch(String),
}

/// Half-width of the central difference that gives the rates of the servo give, s.
pub const GIVE_STEP_S: f64 = 0.001;

/// Steps of the walk checked before a gait is accepted.
pub const CHECK_STEPS: i64 = 4;

/// The stops a gait's whole walk is checked with before the node accepts it: a `/walk false` can
/// close the walk with any step but the first, and a stop with step n differs from the one with
/// step n - 2 only by two step lengths forward (the same motion over other footprints), so the
/// stops with steps 1 (right foot standing) and 2 (left) are every stop there is; and the stop
/// after [`CHECK_STEPS`], which also walks the periodic gait for a while.
pub const CHECK_STOPS: [i64; 3] = [1, 2, CHECK_STEPS];

/// [`check_walk`] with each of [`CHECK_STOPS`]: the first walk that breaks a constraint, or the
/// last one when none does.
pub fn check_walk_stops(plan: &Arc<GaitPlan>, settings: &CostSettings) -> Evaluation {
    let mut last = Evaluation::default();
    for steps in CHECK_STOPS {
        last = check_walk(plan, settings, steps);
        if !last.feasible {
            break;
        }
    }
    last
}

/// Where a walk of `plan` (standing, start, the steps of each of [`CHECK_STOPS`], stop),
/// streamed at one point every `period_s`, would command a joint to move faster than its
/// velocity limit from one point to the next: the node's last guard's rule
/// (`node::guard`), which would stop such a walk mid-step. [`check_walk`] bounds the plan's own
/// joint rates; the commands add the servo give's rate (see [`super::actuator`]), which can take
/// them past the limit where the plan stays within it, the more so the shorter the period.
/// `None` when every move is within its limit (or the walk cannot be made: [`check_walk`] says
/// why).
pub fn command_rate_violation(
    plan: &Arc<GaitPlan>,
    settings: &CostSettings,
    period_s: f64,
) -> Option<String> {
    CHECK_STOPS
        .iter()
        .find_map(|&steps| walk_command_rate(plan, settings, period_s, steps))
}

/// [`command_rate_violation`] for the walk with `steps` steps.
fn walk_command_rate(
    plan: &Arc<GaitPlan>,
    settings: &CostSettings,
    period_s: f64,
    steps: i64,
) -> Option<String> {
    let m = walk_for(plan, 0.0, steps).ok()?;
    let end = m.end_time().unwrap_or(0.0);
    let (_, recs) = record(
        &m,
        settings,
        0.0,
        (end / period_s).ceil() as usize + 1,
        period_s,
    );
    let joints = plan.context().robot.joints();
    for w in recs.windows(2) {
        for (j, joint) in joints.iter().enumerate() {
            let change = (w[1].command[j] - w[0].command[j]).abs();
            let bound = joint.limits.velocity * period_s;
            // The guard's own slack for rounding; NaN is never within.
            let within = change <= bound * (1.0 + 1e-9) + 1e-12;
            if !within {
                return Some(format!(
                    "streamed at {:.0} Hz, the command of '{}' would move {change:.6} rad in \
                     {:.2} ms at walk time {:.3} s of a walk of {steps} steps, past its velocity \
                     limit ({bound:.6} rad): the servo give's rate adds to the plan's",
                    1.0 / period_s,
                    joint.name,
                    period_s * 1e3,
                    w[1].sample.t
                ));
            }
        }
    }
    None
}

/// Duration of the start and stop weight shifts for a gait, s.
pub fn shift_duration(plan: &GaitPlan) -> f64 {
    (2.0 * plan.spec().step_period_s).max(1.0)
}

/// Check a gait over a whole walk: standing, start, `steps` steps, stop, standing again, sampled
/// at 1 kHz, every constraint at every sample.
pub fn check_walk(plan: &Arc<GaitPlan>, settings: &CostSettings, steps: i64) -> Evaluation {
    match walk_for(plan, 0.0, steps) {
        Ok(m) => {
            let end = m.end_time().unwrap_or(0.0);
            let dt = 0.001;
            record(&m, settings, 0.0, (end / dt).ceil() as usize + 1, dt).0
        }
        Err(_) => Evaluation {
            cost: f64::MAX,
            ..Default::default()
        },
    }
}

fn walk_for(plan: &Arc<GaitPlan>, origin_x: f64, steps: i64) -> Result<Walk, WalkError> {
    let mut m = Walk::new(plan.clone(), origin_x, shift_duration(plan))
        .map_err(|e| WalkError::Infeasible(format!("cannot start: {e}")))?;
    if steps > 0 {
        m.stop_at(steps)
            .map_err(|e| WalkError::Infeasible(format!("cannot stop: {e}")))?;
    }
    Ok(m)
}

#[derive(Clone, Debug)]
enum Mode {
    Standing { origin_x: f64 },
    Walking { motion: Box<Walk>, t0: f64 },
}

/// The state machine and what it streams.
#[derive(Debug)]
pub struct Walker {
    robot: Arc<Robot>,
    stand: StandPose,
    stand_sample: Setpoint,
    ctx: Option<Arc<GaitContext>>,
    settings: CostSettings,
    gait: Option<Arc<GaitPlan>>,
    next_gait: Option<Arc<GaitPlan>>,
    mode: Mode,
    restart: bool,
    scratch: RefCell<Option<EvalScratch>>,
    /// The servo give (command minus angle) just before and after a sampled time, per joint.
    give: RefCell<[Vec<f64>; 2]>,
    /// Changes whenever what [`Self::sample`] gives for some time may have changed.
    generation: u64,
}

impl Walker {
    /// A walker that stands in `stand` and has no gait yet; it walks on the feet the roles name
    /// (without them, it only stands).
    pub fn standing(robot: Arc<Robot>, roles: &RobotRoles, stand: StandPose) -> Walker {
        let stand_sample = static_sample(&robot, roles, &stand);
        let ctx = GaitContext::new(robot.clone(), roles, stand.clone())
            .ok()
            .map(Arc::new);
        let scratch = ctx.as_ref().map(|c| EvalScratch::for_context(c));
        let dof = robot.dof();
        Walker {
            robot,
            stand,
            stand_sample,
            ctx,
            settings: CostSettings {
                zmp_weight: 0.5,
                zmp_scale_m: 0.01,
                torque_scale_nm: 1.0,
                samples_per_step: 100,
                min_zmp_margin_m: 0.0,
                balance: super::evaluate::Balance::Full,
                max_pelvis_tilt_rad: std::f64::consts::PI,
                max_effort_fraction: 1.0,
                constraint_margin: 0.0,
                servo_stall_error_rad: 0.0,
                rotor_inertia_kg_m2: 0.0,
            },
            gait: None,
            next_gait: None,
            mode: Mode::Standing { origin_x: 0.0 },
            restart: false,
            scratch: RefCell::new(scratch),
            give: RefCell::new([vec![0.0; dof], vec![0.0; dof]]),
            generation: 0,
        }
    }

    /// The cost settings used for the diagnostics and for checking gaits; their servo model turns
    /// the planned angles into the streamed commands (see [`super::actuator`]), standing included.
    pub fn set_settings(&mut self, settings: CostSettings) {
        self.generation += 1;
        self.settings = settings;
        self.stand_sample.positions.copy_from_slice(&self.stand.q);
        if let Some(ctx) = &self.ctx {
            let still = Still {
                ctx: ctx.clone(),
                q: self.stand.q.clone(),
                base: self.stand.base,
                desired: self.stand_sample.desired_zmp,
            };
            let mut scratch = EvalScratch::for_context(ctx);
            if diagnose(&still, &settings, &mut scratch, 0.0) {
                settings.servo().commands(
                    &self.robot,
                    &self.stand.q,
                    scratch.torques(),
                    &mut self.stand_sample.positions,
                );
            }
        }
    }

    /// Number of joints streamed.
    pub fn dof(&self) -> usize {
        self.robot.dof()
    }

    /// The robot.
    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// The standing pose.
    pub fn stand(&self) -> &StandPose {
        &self.stand
    }

    /// The gait context (robot, feet, stand), when the robot has feet to walk on.
    pub fn context(&self) -> Option<&Arc<GaitContext>> {
        self.ctx.as_ref()
    }

    /// The current gait.
    pub fn gait(&self) -> Option<&Arc<GaitPlan>> {
        self.gait.as_ref()
    }

    /// A number that changes whenever the motion may have changed (a walk started, a stop
    /// planned, a gait or settings applied, a stand reached): while it stays the same,
    /// [`Self::sample`] gives the same setpoint for the same time, so samples may be kept.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// What it is doing.
    pub fn state(&self) -> WalkState {
        match &self.mode {
            Mode::Standing { .. } => WalkState::Standing,
            Mode::Walking { motion, .. } if motion.stop_step().is_some() => WalkState::Stopping,
            Mode::Walking { .. } => WalkState::Walking,
        }
    }

    /// Advance the state machine to time `t` (s, monotonic). When a stop ends here and a walk was
    /// asked for meanwhile (or a new gait applied with `walk`), the walk starts again; if it
    /// cannot, the walker stays standing and the error says why.
    pub fn update(&mut self, t: f64) -> Result<(), WalkError> {
        let Mode::Walking { motion, t0 } = &self.mode else {
            return Ok(());
        };
        if motion.stage(t - t0) != Stage::Stopped {
            return Ok(());
        }
        let origin_x = motion.final_origin_x().unwrap_or(0.0);
        self.generation += 1;
        self.mode = Mode::Standing { origin_x };
        if let Some(g) = self.next_gait.take() {
            self.gait = Some(g);
        }
        if std::mem::take(&mut self.restart) {
            self.request_walk(true, t)?;
        }
        Ok(())
    }

    /// Ask to walk (true) or to stop at the next double support and stand (false).
    pub fn request_walk(&mut self, walk: bool, t: f64) -> Result<(), WalkError> {
        self.generation += 1;
        match (&mut self.mode, walk) {
            (Mode::Standing { origin_x }, true) => {
                let gait = self.gait.clone().ok_or(WalkError::NoGait)?;
                let motion = Box::new(walk_for(&gait, *origin_x, 0)?);
                self.mode = Mode::Walking { motion, t0: t };
                Ok(())
            }
            (Mode::Walking { motion, t0 }, false) => {
                self.restart = false;
                if motion.stop_step().is_none() {
                    let n = motion.next_stop_step(t - *t0);
                    motion
                        .stop_at(n)
                        .map_err(|e| WalkError::Infeasible(format!("cannot stop: {e}")))?;
                }
                Ok(())
            }
            (Mode::Walking { motion, .. }, true) => {
                // Asked to walk while stopping: walk on after the stand is reached.
                if motion.stop_step().is_some() {
                    self.restart = true;
                }
                Ok(())
            }
            (Mode::Standing { .. }, false) => Ok(()),
        }
    }

    /// Move the walk's clock `du` s ahead (behind when negative) of where it would be at the
    /// same time: the touchdown timing's phase shift ([`super::touchdown`]). Nothing while
    /// standing.
    pub fn retime(&mut self, du: f64) {
        if let Mode::Walking { t0, .. } = &mut self.mode
            && du != 0.0
        {
            *t0 -= du;
            self.generation += 1;
        }
    }

    /// Stand at once, without a closing step: for when the stream no longer follows the walk
    /// (the servo loop's guard holds it after a fault). A pending gait becomes the gait; a
    /// pending restart is forgotten.
    pub fn halt(&mut self) {
        self.generation += 1;
        if let Mode::Walking { motion, .. } = &self.mode {
            let origin_x = motion.final_origin_x().unwrap_or(0.0);
            self.mode = Mode::Standing { origin_x };
        }
        if let Some(g) = self.next_gait.take() {
            self.gait = Some(g);
        }
        self.restart = false;
    }

    /// Stand at once back at the origin, as [`Self::halt`] does: for when the robot itself was
    /// put back where it started (a simulation reset).
    pub fn reset(&mut self) {
        self.halt();
        self.mode = Mode::Standing { origin_x: 0.0 };
    }

    /// Use `plan` from now on: at once when standing (and start walking when `walk`), or through
    /// a stop and a fresh start when walking. The plan must have been checked with [`check_walk`].
    pub fn apply(&mut self, plan: Arc<GaitPlan>, walk: bool, t: f64) -> Result<(), WalkError> {
        if let Some(why) = self.plan_mismatch(&plan) {
            return Err(WalkError::Mismatch(why));
        }
        self.generation += 1;
        // Nothing changes unless the whole request can be carried out.
        match self.mode {
            Mode::Standing { origin_x } => {
                if walk {
                    let motion = Box::new(walk_for(&plan, origin_x, 0)?);
                    self.mode = Mode::Walking { motion, t0: t };
                }
                self.gait = Some(plan);
            }
            Mode::Walking { .. } => {
                if walk {
                    // Refuse now a gait that could not start after the stop, rather than stop
                    // and stand.
                    walk_for(&plan, 0.0, 0)?;
                }
                self.request_walk(false, t)?;
                self.next_gait = Some(plan);
                self.restart = walk;
            }
        }
        Ok(())
    }

    /// Why `plan` cannot be streamed on this walker's robot, if it cannot: the robots must have
    /// the same name and the same actuated joints, in the same order, with the same limits (a
    /// plan made for other limits would be streamed against the wrong guards).
    fn plan_mismatch(&self, plan: &GaitPlan) -> Option<String> {
        let Some(ctx) = &self.ctx else {
            return Some("this walker's robot has no feet to walk on".into());
        };
        let theirs = &plan.context().robot;
        if Arc::ptr_eq(ctx, plan.context()) || Arc::ptr_eq(&self.robot, theirs) {
            return None;
        }
        let ours = &self.robot;
        if theirs.name() != ours.name() {
            return Some(format!(
                "the gait's robot is '{}', this one is '{}'",
                theirs.name(),
                ours.name()
            ));
        }
        if theirs.dof() != ours.dof() {
            return Some(format!(
                "the gait's robot has {} actuated joints, this one {}",
                theirs.dof(),
                ours.dof()
            ));
        }
        for (k, (a, b)) in theirs.joints().iter().zip(ours.joints()).enumerate() {
            if a.name != b.name {
                return Some(format!(
                    "actuated joint {k} is '{}' in the gait's robot, '{}' in this one",
                    a.name, b.name
                ));
            }
            if a.limits != b.limits {
                let show = |l: &crate::model::JointLimits| {
                    format!(
                        "[{}, {}] rad, {} rad/s, {} N m",
                        l.lower, l.upper, l.velocity, l.effort
                    )
                };
                return Some(format!(
                    "joint '{}' has limits {} in the gait's robot, {} in this one",
                    a.name,
                    show(&a.limits),
                    show(&b.limits)
                ));
            }
        }
        None
    }

    /// The setpoint at time `t` (s); pure, no allocation. False when there is none: the
    /// kinematics of the walk failed there (which a checked gait never does); `out` is then left
    /// as it was, and the caller decides what to hold (never a jump to the stand).
    #[must_use]
    pub fn sample(&self, t: f64, out: &mut Setpoint) -> bool {
        match &self.mode {
            Mode::Standing { origin_x } => {
                out.clone_from(&self.stand_sample);
                out.zmp[0] += origin_x;
                out.desired_zmp[0] += origin_x;
                out.com[0] += origin_x;
                true
            }
            Mode::Walking { motion, t0 } => self.sample_motion(motion, t - t0, out),
        }
    }

    /// The setpoint `u` s into `motion` (a walk of a checked gait), exactly as [`Self::sample`]
    /// streams it while walking; for timing the stream before it starts.
    #[must_use]
    pub fn sample_walk(&self, motion: &Walk, u: f64, out: &mut Setpoint) -> bool {
        self.sample_motion(motion, u, out)
    }

    /// The setpoint at time `t` as [`Self::sample`] gives it, but with the plan's joint rates
    /// alone (the servo give's rates left out), and the give itself (command minus planned
    /// angle, rad) in `give`: one evaluation instead of three. [`TickSamples`] adds the give's
    /// rates from the neighbouring ticks. False as for [`Self::sample`].
    #[must_use]
    pub fn sample_plain(&self, t: f64, out: &mut Setpoint, give: &mut [f64]) -> bool {
        match &self.mode {
            Mode::Standing { .. } => {
                let ok = self.sample(t, out);
                for ((g, c), q) in give.iter_mut().zip(&out.positions).zip(&self.stand.q) {
                    *g = c - q;
                }
                ok
            }
            Mode::Walking { motion, t0 } => self.sample_walk_plain(motion, t - t0, out, give),
        }
    }

    /// [`Self::sample_plain`] `u` s into `motion`, as [`Self::sample_walk`] is to
    /// [`Self::sample`]: for timing the stream before it starts.
    #[must_use]
    pub fn sample_walk_plain(
        &self,
        motion: &Walk,
        u: f64,
        out: &mut Setpoint,
        give: &mut [f64],
    ) -> bool {
        let mut guard = self.scratch.borrow_mut();
        let Some(scratch) = guard.as_mut() else {
            return false;
        };
        if !self.fill_motion(motion, u, scratch, out) {
            return false;
        }
        let (smp, _) = scratch.last();
        for ((g, c), q) in give.iter_mut().zip(&out.positions).zip(&smp.q) {
            *g = c - q;
        }
        true
    }

    /// Evaluate `motion` at `u` (clamped at 0) into `scratch` and copy the commands, the plan's
    /// rates and the diagnostics into `out`.
    fn fill_motion(
        &self,
        motion: &Walk,
        u: f64,
        scratch: &mut EvalScratch,
        out: &mut Setpoint,
    ) -> bool {
        if !diagnose(motion, &self.settings, scratch, u.max(0.0)) {
            return false;
        }
        let (smp, d) = scratch.last();
        let servo = self.settings.servo();
        servo.commands(&self.robot, &smp.q, scratch.torques(), &mut out.positions);
        out.velocities.copy_from_slice(&smp.qd);
        out.accelerations.copy_from_slice(&smp.qdd);
        out.zmp = d.zmp;
        out.desired_zmp = d.desired;
        out.com = d.com;
        out.margin = d.margin;
        out.phase = smp.phase;
        out.gait_time = u.max(0.0);
        let w = smp.base.twist.angular;
        out.base_attitude = Attitude::of_rotation(&smp.base.pose.rot, [w.x, w.y]);
        out.landing = self
            .ctx
            .as_deref()
            .filter(|_| motion.stage(u) == Stage::Walking)
            .map(|ctx| {
                let spec = motion.plan().spec();
                let ss = spec.single_support_s();
                let footfall = ss + super::SET_DOWN_RATIO * (spec.step_period_s - ss);
                let side = smp.stance.other();
                let sole = self.robot.pose_in_root(ctx.feet.get(side).sole, &smp.q);
                Landing {
                    side,
                    left_s: footfall - smp.tau,
                    height_m: smp.base.pose.compose(&sole).pos.z,
                }
            });
        out.stance_zmp = smp
            .phase
            .stance()
            .zip(self.ctx.as_deref())
            .map(|(side, ctx)| {
                let sole = smp
                    .base
                    .pose
                    .compose(&self.robot.pose_in_root(ctx.feet.get(side).sole, &smp.q));
                let on_floor = nalgebra::Point3::new(d.zmp[0], d.zmp[1], sole.pos.z);
                let p = sole.inverse().transform_point(&on_floor);
                [p.x, p.y]
            });
        true
    }

    fn sample_motion(&self, motion: &Walk, u: f64, out: &mut Setpoint) -> bool {
        let mut guard = self.scratch.borrow_mut();
        let Some(scratch) = guard.as_mut() else {
            return false;
        };
        let servo = self.settings.servo();
        // With a servo model the commands move with the load as well as with the angles: their
        // rates are the plan's plus the give's, a central difference over +-GIVE_STEP_S (two more
        // evaluations, done first so the scratch ends on the sample itself). In the first
        // GIVE_STEP_S of a walk the robot is still at rest and the give's rates are left out.
        let h = GIVE_STEP_S;
        let rates = servo.stall_error_rad > 0.0 && u >= h;
        let mut give = self.give.borrow_mut();
        let mut ok = true;
        if rates {
            for (k, t) in [u - h, u + h].into_iter().enumerate() {
                ok &= diagnose(motion, &self.settings, scratch, t);
                for (j, joint) in self.robot.joints().iter().enumerate() {
                    give[k][j] = servo.offset(joint.limits.effort, scratch.torques()[j]);
                }
            }
        }
        ok &= self.fill_motion(motion, u, scratch, out);
        if !ok {
            return false;
        }
        if rates {
            let (smp, _) = scratch.last();
            for j in 0..out.positions.len() {
                let (a, b, c) = (give[0][j], out.positions[j] - smp.q[j], give[1][j]);
                out.velocities[j] += (c - a) / (2.0 * h);
                out.accelerations[j] += (c - 2.0 * b + a) / (h * h);
            }
        }
        true
    }
}

/// The setpoints of the servo's ticks (tick `i` at `i` periods), each evaluated once while the
/// walker's [`Walker::generation`] stays the same: the stream's look-ahead points of one tick
/// are mostly those of the tick before, so in a steady walk a tick evaluates one new point.
/// Their rates are [`Walker::sample`]'s: the give's rates are central differences over
/// +-[`GIVE_STEP_S`], taken from the neighbouring ticks when the period is that long (1 kHz:
/// one evaluation a tick), from two more evaluations at +-1 ms when it is longer (three a
/// tick). Pure computation, no allocation after [`TickSamples::new`].
#[derive(Debug)]
pub struct TickSamples {
    period_s: f64,
    /// The neighbouring ticks give the give's rates (the period is [`GIVE_STEP_S`]).
    neighbours: bool,
    generation: Option<u64>,
    slots: Vec<TickSlot>,
    /// For the evaluations at +-[`GIVE_STEP_S`].
    spare: Setpoint,
    evaluations: u64,
}

#[derive(Debug)]
struct TickSlot {
    /// Tick index held, with whether its sample succeeded; None when empty.
    tick: Option<(u64, bool)>,
    sample: Setpoint,
    /// The give at the tick, and (when not from the neighbours) at -+[`GIVE_STEP_S`] from it.
    give: [Vec<f64>; 3],
}

impl TickSamples {
    /// Room for the ticks one look-ahead window uses: the tick itself, `points` ahead, and the
    /// neighbours on either side for the rates.
    pub fn new(dof: usize, period_s: f64, points: usize) -> TickSamples {
        TickSamples {
            period_s,
            neighbours: (period_s - GIVE_STEP_S).abs() < 1e-12,
            generation: None,
            evaluations: 0,
            spare: Setpoint::new(dof),
            slots: (0..Self::span(points))
                .map(|_| TickSlot {
                    tick: None,
                    sample: Setpoint::new(dof),
                    give: std::array::from_fn(|_| vec![0.0; dof]),
                })
                .collect(),
        }
    }

    /// Walker samples evaluated so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// Ticks held for `points` look-ahead points: the most a tick evaluates.
    pub fn span(points: usize) -> usize {
        points + 3
    }

    /// Tick `i`'s time, s.
    pub fn time(&self, i: u64) -> f64 {
        i as f64 * self.period_s
    }

    /// The slot of tick `i`, evaluated now unless held.
    fn slot(&mut self, walker: &Walker, i: u64) -> usize {
        let n = self.slots.len();
        let k = (i % n as u64) as usize;
        let t = self.time(i);
        let slot = &mut self.slots[k];
        if slot.tick.map(|(held, _)| held) != Some(i) {
            let mut ok = walker.sample_plain(t, &mut slot.sample, &mut slot.give[1]);
            self.evaluations += 1;
            let gives = walker.settings.servo().stall_error_rad > 0.0;
            if gives && !self.neighbours && ok && slot.sample.gait_time >= GIVE_STEP_S {
                for (g, dt) in [(0, -GIVE_STEP_S), (2, GIVE_STEP_S)] {
                    ok &= walker.sample_plain(t + dt, &mut self.spare, &mut slot.give[g]);
                    self.evaluations += 1;
                }
            }
            slot.tick = Some((i, ok));
        }
        k
    }

    /// The setpoint of tick `i` into `out`, as [`Walker::sample`] gives it. False when the
    /// walker has none there; `out` is then left as it was.
    #[must_use]
    pub fn setpoint(&mut self, walker: &Walker, i: u64, out: &mut Setpoint) -> bool {
        if self.generation != Some(walker.generation()) {
            self.generation = Some(walker.generation());
            for s in &mut self.slots {
                s.tick = None;
            }
        }
        let c = self.slot(walker, i);
        if self.slots[c].tick != Some((i, true)) {
            return false;
        }
        out.clone_from(&self.slots[c].sample);
        // The walker leaves the give's rates out without a servo model, and in the walk's first
        // GIVE_STEP_S (at rest).
        if walker.settings.servo().stall_error_rad <= 0.0 || out.gait_time < GIVE_STEP_S || i == 0 {
            return true;
        }
        let h = GIVE_STEP_S;
        let (lo, hi) = if self.neighbours {
            let (a, b) = (self.slot(walker, i - 1), self.slot(walker, i + 1));
            let ok = |k: usize| self.slots[k].tick.is_some_and(|(_, ok)| ok);
            if !(ok(a) && ok(b)) {
                return false;
            }
            (&self.slots[a].give[1], &self.slots[b].give[1])
        } else {
            (&self.slots[c].give[0], &self.slots[c].give[2])
        };
        let mid = &self.slots[c].give[1];
        for j in 0..out.velocities.len() {
            out.velocities[j] += (hi[j] - lo[j]) / (2.0 * h);
            out.accelerations[j] += (hi[j] - 2.0 * mid[j] + lo[j]) / (h * h);
        }
        true
    }
}

/// A pose held still on both feet, as a [`Sampler`]: for the stand's torques, computed exactly as
/// a walk's (both feet sharing the load, the ZMP at the stand's).
struct Still {
    ctx: Arc<GaitContext>,
    q: Vec<f64>,
    base: crate::model::Placement,
    desired: [f64; 2],
}

impl Sampler for Still {
    fn context(&self) -> &Arc<GaitContext> {
        &self.ctx
    }

    fn sample_at(
        &self,
        t: f64,
        out: &mut GaitSample,
        _: &mut SampleScratch,
    ) -> Result<(), crate::model::IkError> {
        out.t = t;
        out.q.copy_from_slice(&self.q);
        out.qd.fill(0.0);
        out.qdd.fill(0.0);
        out.base = crate::model::BaseState::at_rest(self.base);
        out.stance = Side::Left;
        out.phase = Phase::DoubleStance;
        out.step = 0;
        out.tau = 0.0;
        out.desired_zmp = self.desired;
        Ok(())
    }
}

/// The setpoint of a pose held still: the ZMP is the centre of mass projected on the floor.
fn static_sample(robot: &Robot, roles: &RobotRoles, stand: &StandPose) -> Setpoint {
    let mut s = Setpoint::new(robot.dof());
    s.positions.copy_from_slice(&stand.q);
    let mut ws = robot.workspace();
    let zeros = vec![0.0; robot.dof()];
    let mut tau = vec![0.0; robot.dof()];
    let base = crate::model::BaseState::at_rest(stand.base);
    let w = robot.required_contact_wrench(
        &mut ws,
        &base,
        JointState::new(&stand.q, &zeros, &zeros),
        crate::model::GRAVITY,
        &mut tau,
    );
    let zmp = zmp_from_wrench(&w).unwrap_or_else(|| Point2::new(stand.com.x, stand.com.y));
    s.zmp = [zmp.x, zmp.y];
    s.com = [stand.com.x, stand.com.y, stand.com.z];
    if let Ok(feet) = Feet::find(robot, roles) {
        let poly = feet.support_polygon(&ws, &Side::BOTH);
        let c = poly.centroid();
        s.desired_zmp = [c.x, c.y];
        s.margin = poly.signed_distance(&zmp);
    }
    s.phase = Phase::DoubleStance;
    s.base_attitude = Attitude::of_rotation(&stand.base.rot, [0.0; 2]);
    s
}

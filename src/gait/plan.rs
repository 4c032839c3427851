//! The walking gait as a function of time, built from three key poses per step.
//!
//! Per step (period `T`): single support from toe-off (`tau = 0`) through the swing apex to heel
//! strike (`tau = T_ss`), then double support to `T`. Step 0 stands on the left foot; step 1 is its
//! left/right mirror image; the cycle repeats every `2T`, advancing one step length per step.
//!
//! Every joint follows a periodic C2 cubic spline through its six knots per cycle (the three key
//! poses and their mirror images). The equalities of the paper's closed chain are then met by
//! construction and repair, never by penalty:
//! - single support: the stance leg follows its spline, and the base follows from the stance sole
//!   staying flat and fixed (forward kinematics inverted), so the stance foot cannot move;
//! - the swing leg follows its spline in mid-swing and blends (quintic smoothstep, C2) into the
//!   leg inverse kinematics that holds its sole on the lift-off or landing footprint, so the foot
//!   leaves and meets the floor flat with zero velocity and acceleration (no impact);
//! - double support: the base moves from the pose its rear leg's spline gives to the pose its front
//!   leg's spline gives (a C2 blend of the two), and both legs are solved by inverse kinematics,
//!   so both feet stay fixed (the closed chain) and the motion joins the next step's C2.
//!
//! Joint velocities and accelerations are central differences in time of this position-level map
//! (it is C2, so the differences converge); the base's velocity and acceleration then follow
//! exactly from the stance sole being fixed ([`crate::model::Robot::base_for_fixed_link`]).

use super::mirror::Mirror;
use super::setpoint::Phase;
use super::spline::{PeriodicSpline, SplineError, smoother_step};
use super::stand::{Legs, StandPose};
use crate::model::spatial::rotation_log;
use crate::model::{BaseState, Feet, IkError, ModelError, Placement, Robot, Side, Workspace};
use nalgebra::{Rotation3, Vector3};
use std::sync::Arc;

/// Step timing and geometry: the gait's inputs. Its serde form is the `gait:` section of the
/// params file and the `spec:` of `gait.yaml` (unknown keys are errors, a missing one takes the
/// default).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitSpec {
    /// Forward displacement of one step, m.
    pub step_length_m: f64,
    /// Swing-sole clearance at the apex, m.
    pub step_height_m: f64,
    /// One step (half a cycle), s.
    pub step_period_s: f64,
    /// Fraction of a step spent in double support.
    pub double_support_ratio: f64,
    /// Apex time as a fraction of single support.
    pub apex_ratio: f64,
    /// Fraction of single support, at each end, over which the swing leg blends into its
    /// footprint lock.
    pub blend_ratio: f64,
    /// Amplitude of the counter-phase arm swing at the shoulder pitch joints, rad (0: hold).
    pub arm_swing_rad: f64,
    /// How far above its footprint the swing sole arrives at the end of single support, m; it is
    /// set down on the footprint over the first [`SET_DOWN_RATIO`] of double support, while its
    /// share of the load is still small. Servo give and floor compliance leave the real robot
    /// lower than planned; a sole planned to meet the floor exactly meets it early, at the slow end
    /// of its descent, and takes load in single support.
    pub landing_clearance_m: f64,
}

/// Fraction of double support over which the landed sole is set down from its clearance.
pub const SET_DOWN_RATIO: f64 = 0.5;

impl GaitSpec {
    /// Single-support duration, s.
    pub fn single_support_s(&self) -> f64 {
        self.step_period_s * (1.0 - self.double_support_ratio)
    }

    /// Times of the three key poses within a step: toe-off, apex, heel strike, s.
    pub fn key_times(&self) -> [f64; 3] {
        let ss = self.single_support_s();
        [0.0, ss * self.apex_ratio, ss]
    }

    /// One full cycle (two steps), s.
    pub fn cycle_s(&self) -> f64 {
        2.0 * self.step_period_s
    }
}

/// Why a gait could not be built or sampled.
#[derive(Debug, thiserror::Error)]
pub enum GaitError {
    /// The robot model lacks something.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Leg inverse kinematics failed (a footprint out of reach).
    #[error("{what}: {source}")]
    Ik {
        /// Where.
        what: String,
        /// The failure.
        source: IkError,
    },
    /// The key-pose timing is degenerate.
    #[error(transparent)]
    Spline(#[from] SplineError),
    /// A key-pose vector has the wrong size.
    #[error("key poses: expected {expected} values, got {got}")]
    Dimension {
        /// Expected.
        expected: usize,
        /// Got.
        got: usize,
    },
}

/// What a gait needs to know about the robot, computed once.
#[derive(Clone, Debug)]
pub struct GaitContext {
    /// The robot.
    pub robot: Arc<Robot>,
    /// Its feet.
    pub feet: Feet,
    /// Its leg chains.
    pub legs: Legs,
    /// The mirror map.
    pub mirror: Mirror,
    /// The standing pose (nominal arms, footprints, pelvis height).
    pub stand: StandPose,
    /// Shoulder pitch joints and the sign of their swing (left +, right -).
    pub arm_pitch: Vec<(usize, f64)>,
    /// Whether the legs can move the pelvis sideways (hip and ankle roll): full 3-D balance.
    pub lateral: bool,
}

impl GaitContext {
    /// The robot standing as `params.stand` says (bent knees, nominal arms at zero).
    pub fn from_params(
        robot: Arc<Robot>,
        params: &crate::app::params::Params,
    ) -> Result<Arc<GaitContext>, GaitError> {
        let nominal = vec![0.0; robot.dof()];
        let stand = StandPose::compute(&robot, &nominal, params.stand.pelvis_drop_m).map_err(
            |e| match e {
                super::stand::StandError::Model(m) => GaitError::Model(m),
                super::stand::StandError::Unreachable { source, .. } => GaitError::Ik {
                    what: format!(
                        "stand pose with pelvis drop {} m",
                        params.stand.pelvis_drop_m
                    ),
                    source,
                },
            },
        )?;
        Ok(Arc::new(GaitContext::new(robot, stand)?))
    }

    /// Build for a robot standing in `stand`.
    pub fn new(robot: Arc<Robot>, stand: StandPose) -> Result<GaitContext, GaitError> {
        let feet = Feet::find(&robot)?;
        let legs = Legs::new(&robot, &feet);
        let mirror = Mirror::new(&robot)?;
        let arm_pitch = Side::BOTH
            .iter()
            .filter_map(|s| {
                let sign = if *s == Side::Left { 1.0 } else { -1.0 };
                robot
                    .joint_index(&format!("{}_shoulder_pitch", s.prefix()))
                    .map(|j| (j, sign))
            })
            .collect();
        let lateral = robot.joint_index("left_hip_roll").is_some()
            && robot.joint_index("right_hip_roll").is_some();
        Ok(GaitContext {
            robot,
            feet,
            legs,
            mirror,
            stand,
            arm_pitch,
            lateral,
        })
    }

    /// The leg joints of one side, root first.
    pub fn leg_joints(&self, side: Side) -> &[usize] {
        &self.legs.get(side).joints
    }

    /// Number of decision variables: the stance leg's joints at the three key poses.
    pub fn decision_len(&self) -> usize {
        3 * self.leg_joints(Side::Left).len()
    }

    /// The sole pose in the world of `side` at footprint number `n` (footprints advance by one
    /// step length each; the left foot stands on even numbers, the right on odd).
    pub fn footprint(&self, side: Side, n: i64, spec: &GaitSpec) -> Placement {
        let stand = &self.stand.soles[side as usize];
        let mut p = *stand;
        p.pos.x = stand.pos.x + n as f64 * spec.step_length_m;
        p.pos.z = 0.0;
        p
    }

    /// The base pose for which the sole of `side` is at `sole_world` with joints `q`.
    pub fn base_from_sole(&self, side: Side, sole_world: &Placement, q: &[f64]) -> Placement {
        let in_root = self.robot.pose_in_root(self.feet.get(side).sole, q);
        sole_world.compose(&in_root.inverse())
    }

    /// Solve the leg of `side` so its sole is at `sole_world` with the base at `base`.
    pub fn solve_leg(
        &self,
        side: Side,
        base: &Placement,
        sole_world: &Placement,
        q: &mut [f64],
    ) -> Result<(), IkError> {
        let target = base.inverse().compose(sole_world);
        self.legs
            .get(side)
            .solve(&self.robot, &target, q)
            .map(|_| ())
    }
}

/// The three key poses of step 0 (left stance), as full joint vectors after repair.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KeyPoses {
    /// Toe-off, apex, heel strike; joint positions in URDF order, rad.
    pub poses: [Vec<f64>; 3],
}

impl KeyPoses {
    /// The decision vector: the left (stance) leg's joints at the three key poses.
    pub fn decision(&self, ctx: &GaitContext) -> Vec<f64> {
        let leg = ctx.leg_joints(Side::Left);
        self.poses
            .iter()
            .flat_map(|q| leg.iter().map(|&j| q[j]))
            .collect()
    }

    /// Key poses from a decision vector: the stance leg takes `x`, the other joints the stand's
    /// nominal, and the swing leg is repaired by inverse kinematics onto its footprints (toe-off,
    /// heel strike) and its apex (sole flat, `step_height_m` above the floor, midway), warm-started
    /// from `warm`.
    pub fn from_decision(
        ctx: &GaitContext,
        spec: &GaitSpec,
        x: &[f64],
        warm: &KeyPoses,
    ) -> Result<KeyPoses, GaitError> {
        let leg = ctx.leg_joints(Side::Left);
        if x.len() != 3 * leg.len() {
            return Err(GaitError::Dimension {
                expected: 3 * leg.len(),
                got: x.len(),
            });
        }
        let mut poses = warm.poses.clone();
        for (k, q) in poses.iter_mut().enumerate() {
            for (i, &j) in leg.iter().enumerate() {
                q[j] = x[k * leg.len() + i];
            }
            let stance = ctx.footprint(Side::Left, 0, spec);
            let base = ctx.base_from_sole(Side::Left, &stance, q);
            let target = swing_target(ctx, spec, k);
            ctx.solve_leg(Side::Right, &base, &target, q)
                .map_err(|source| GaitError::Ik {
                    what: format!("key pose {k}: swing leg to its {}", KEY_NAMES[k]),
                    source,
                })?;
        }
        Ok(KeyPoses { poses })
    }

    /// A physically reasoned first guess: the pelvis at the stand's height and attitude, moving
    /// forward at one step length per step and swaying sideways over the stance foot with the
    /// amplitude a linear inverted pendulum needs to put its ZMP under the stance sole
    /// (`A (1 + w^2 z / g) = y_sole`, `w = pi / T`); the legs placed by inverse kinematics.
    pub fn initial(ctx: &GaitContext, spec: &GaitSpec) -> Result<KeyPoses, GaitError> {
        let stand = &ctx.stand;
        let stance = ctx.footprint(Side::Left, 0, spec);
        let y_sole = stance.pos.y - stand.base.pos.y;
        let sway = if ctx.lateral {
            let w = std::f64::consts::PI / spec.step_period_s;
            y_sole / (1.0 + w * w * stand.com.z / crate::model::GRAVITY)
        } else {
            0.0
        };
        let speed = spec.step_length_m / spec.step_period_s;
        let ss = spec.single_support_s();
        let x_rel = stand.base.pos.x - stand.soles[0].pos.x;
        let times = spec.key_times();
        let mut poses: [Vec<f64>; 3] = [stand.q.clone(), stand.q.clone(), stand.q.clone()];
        for (k, q) in poses.iter_mut().enumerate() {
            let tau = times[k];
            let phase = std::f64::consts::PI * (tau - 0.5 * ss) / spec.step_period_s;
            let mut base = stand.base;
            base.pos.x = stance.pos.x + x_rel + speed * (tau - 0.5 * ss);
            base.pos.y = stand.base.pos.y + sway * phase.cos();
            ctx.solve_leg(Side::Left, &base, &stance, q)
                .map_err(|source| GaitError::Ik {
                    what: format!("initial key pose {k}: stance leg"),
                    source,
                })?;
            let target = swing_target(ctx, spec, k);
            ctx.solve_leg(Side::Right, &base, &target, q)
                .map_err(|source| GaitError::Ik {
                    what: format!("initial key pose {k}: swing leg to its {}", KEY_NAMES[k]),
                    source,
                })?;
        }
        Ok(KeyPoses { poses })
    }
}

const KEY_NAMES: [&str; 3] = ["lift-off footprint", "apex", "landing footprint"];

/// The swing (right) sole's world pose at key pose `k` of step 0.
fn swing_target(ctx: &GaitContext, spec: &GaitSpec, k: usize) -> Placement {
    match k {
        0 => ctx.footprint(Side::Right, -1, spec),
        2 => ctx.footprint(Side::Right, 1, spec),
        _ => {
            let mut p = ctx.footprint(Side::Right, 0, spec);
            p.pos.z = spec.step_height_m;
            p
        }
    }
}

/// A position-level sample: joints and base pose.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseSample {
    /// Joint positions, rad.
    pub q: Vec<f64>,
    /// Base pose in the world.
    pub base: Placement,
}

/// A full kinematic sample: what dynamics needs.
#[derive(Clone, Debug, PartialEq)]
pub struct GaitSample {
    /// Time, s.
    pub t: f64,
    /// Joint positions, rad.
    pub q: Vec<f64>,
    /// Joint velocities, rad/s.
    pub qd: Vec<f64>,
    /// Joint accelerations, rad/s^2.
    pub qdd: Vec<f64>,
    /// Base pose and motion.
    pub base: BaseState,
    /// The stance foot of the current step.
    pub stance: Side,
    /// The support phase.
    pub phase: Phase,
    /// Global step number.
    pub step: i64,
    /// Time within the step, s.
    pub tau: f64,
    /// The desired ZMP (the middle line of the support region), m.
    pub desired_zmp: [f64; 2],
}

impl GaitSample {
    /// A zeroed sample for `dof` joints.
    pub fn new(dof: usize) -> Self {
        Self {
            t: 0.0,
            q: vec![0.0; dof],
            qd: vec![0.0; dof],
            qdd: vec![0.0; dof],
            base: BaseState::at_rest(Placement::identity()),
            stance: Side::Left,
            phase: Phase::DoubleStance,
            step: 0,
            tau: 0.0,
            desired_zmp: [0.0; 2],
        }
    }
}

/// Scratch buffers for sampling, one per thread.
#[derive(Clone, Debug)]
pub struct SampleScratch {
    minus: PoseSample,
    plus: PoseSample,
    tmp: Vec<f64>,
    pub(crate) ws: Workspace,
}

/// Time step of the central differences, s.
const DIFF_STEP_S: f64 = 5e-4;

impl SampleScratch {
    /// Buffers for a robot.
    pub fn new(ctx: &GaitContext) -> Self {
        let dof = ctx.robot.dof();
        let pose = PoseSample {
            q: vec![0.0; dof],
            base: Placement::identity(),
        };
        SampleScratch {
            minus: pose.clone(),
            plus: pose,
            tmp: vec![0.0; dof],
            ws: ctx.robot.workspace(),
        }
    }

    /// The spare joint buffer.
    pub(crate) fn tmp_mut(&mut self) -> &mut [f64] {
        &mut self.tmp
    }

    /// The two neighbouring poses and the spare buffer.
    pub(crate) fn pair_mut(&mut self) -> (&mut PoseSample, &mut PoseSample, &mut [f64]) {
        (&mut self.minus, &mut self.plus, &mut self.tmp)
    }

    /// The workspace.
    pub(crate) fn workspace_mut(&mut self) -> &mut Workspace {
        &mut self.ws
    }

    /// Central differences of the neighbouring poses around `q`.
    pub(crate) fn differences(&self, q: &[f64], qd: &mut [f64], qdd: &mut [f64], h: f64) {
        for j in 0..q.len() {
            let (a, b, c) = (self.minus.q[j], q[j], self.plus.q[j]);
            qd[j] = (c - a) / (2.0 * h);
            qdd[j] = (c - 2.0 * b + a) / (h * h);
        }
    }
}

/// A gait: the key poses, their splines, and how to sample them.
#[derive(Clone, Debug)]
pub struct GaitPlan {
    ctx: Arc<GaitContext>,
    spec: GaitSpec,
    key: KeyPoses,
    spline: PeriodicSpline,
}

impl GaitPlan {
    /// Build the splines through `key` (step 0) and its mirror image (step 1).
    pub fn new(ctx: Arc<GaitContext>, spec: GaitSpec, key: KeyPoses) -> Result<Self, GaitError> {
        let times = spec.key_times();
        let t = spec.step_period_s;
        let knots = [
            times[0],
            times[1],
            times[2],
            t + times[0],
            t + times[1],
            t + times[2],
        ];
        let mut values: Vec<Vec<f64>> = key.poses.to_vec();
        for q in &key.poses {
            values.push(ctx.mirror.mirrored(q));
        }
        let spline = PeriodicSpline::new(&knots, &values, spec.cycle_s())?;
        Ok(GaitPlan {
            ctx,
            spec,
            key,
            spline,
        })
    }

    /// The step parameters.
    pub fn spec(&self) -> &GaitSpec {
        &self.spec
    }

    /// The key poses.
    pub fn key_poses(&self) -> &KeyPoses {
        &self.key
    }

    /// The robot context.
    pub fn context(&self) -> &Arc<GaitContext> {
        &self.ctx
    }

    /// The joint splines.
    pub fn spline(&self) -> &PeriodicSpline {
        &self.spline
    }

    /// Scratch for [`GaitPlan::sample`].
    pub fn scratch(&self) -> SampleScratch {
        let dof = self.ctx.robot.dof();
        let pose = PoseSample {
            q: vec![0.0; dof],
            base: Placement::identity(),
        };
        SampleScratch {
            minus: pose.clone(),
            plus: pose,
            tmp: vec![0.0; dof],
            ws: self.ctx.robot.workspace(),
        }
    }

    /// Step number, stance side and time within the step at `t`.
    pub fn step_at(&self, t: f64) -> (i64, Side, f64) {
        let n = (t / self.spec.step_period_s).floor();
        let tau = t - n * self.spec.step_period_s;
        let n = n as i64;
        let side = if n.rem_euclid(2) == 0 {
            Side::Left
        } else {
            Side::Right
        };
        (n, side, tau)
    }

    /// The footprints of the regular step under way at gait time `t`.
    pub fn frame_at(&self, t: f64) -> StepFrame {
        let (n, stance, tau) = self.step_at(t);
        let swing = stance.other();
        StepFrame {
            step: n,
            stance,
            tau,
            stance_sole: self.ctx.footprint(stance, n, &self.spec),
            liftoff: self.ctx.footprint(swing, n - 1, &self.spec),
            landing: self.ctx.footprint(swing, n + 1, &self.spec),
            swing: SwingPath::Spline,
        }
    }

    /// Joint positions and base pose at `t` (s since the gait's start, any real).
    pub fn pose_at(&self, t: f64, out: &mut PoseSample, tmp: &mut [f64]) -> Result<(), IkError> {
        self.pose_in_frame(t, &self.frame_at(t), out, tmp)
    }

    /// Joint positions and base pose at gait time `t` for the step described by `f` (footprints
    /// and swing path may differ from the regular gait's, as in starting and stopping steps).
    pub fn pose_in_frame(
        &self,
        t: f64,
        f: &StepFrame,
        out: &mut PoseSample,
        tmp: &mut [f64],
    ) -> Result<(), IkError> {
        let ctx = &*self.ctx;
        let (stance, tau) = (f.stance, f.tau);
        let swing = stance.other();
        self.spline.eval_all(t, &mut out.q, None, None);
        self.add_arm_swing(t, &mut out.q);
        let ss = self.spec.single_support_s();
        let mut landing = f.landing;
        landing.pos.z += landing_lift(&self.spec, tau);
        let f = &StepFrame { landing, ..*f };
        if tau < ss {
            out.base = ctx.base_from_sole(stance, &f.stance_sole, &out.q);
            match f.swing {
                SwingPath::Spline => {
                    let blend = self.spec.blend_ratio * ss;
                    let (w, foot) = if tau < blend {
                        (1.0 - smoother_step(tau / blend), &f.liftoff)
                    } else if tau > ss - blend {
                        (smoother_step((tau - (ss - blend)) / blend), &f.landing)
                    } else {
                        (0.0, &f.landing)
                    };
                    if w > 0.0 {
                        tmp.copy_from_slice(&out.q);
                        ctx.solve_leg(swing, &out.base, foot, tmp)?;
                        for &j in ctx.leg_joints(swing) {
                            out.q[j] = (1.0 - w) * out.q[j] + w * tmp[j];
                        }
                    }
                }
                SwingPath::Cartesian => {
                    let foot = swing_arc(&f.liftoff, &f.landing, tau / ss, self.spec.step_height_m);
                    ctx.solve_leg(swing, &out.base, &foot, &mut out.q)?;
                }
            }
        } else {
            let from = ctx.base_from_sole(stance, &f.stance_sole, &out.q);
            let to = ctx.base_from_sole(swing, &f.landing, &out.q);
            let u = smoother_step((tau - ss) / (self.spec.step_period_s - ss));
            out.base = interpolate(&from, &to, u);
            ctx.solve_leg(stance, &out.base, &f.stance_sole, &mut out.q)?;
            ctx.solve_leg(swing, &out.base, &f.landing, &mut out.q)?;
        }
        Ok(())
    }

    fn add_arm_swing(&self, t: f64, q: &mut [f64]) {
        if self.spec.arm_swing_rad == 0.0 {
            return;
        }
        let c = (std::f64::consts::PI * t / self.spec.step_period_s).cos();
        for &(j, sign) in &self.ctx.arm_pitch {
            q[j] += sign * self.spec.arm_swing_rad * c;
        }
    }

    /// The full sample at `t`: joints with velocities and accelerations, the base motion that
    /// keeps the stance sole fixed, and the phase.
    pub fn sample(
        &self,
        t: f64,
        out: &mut GaitSample,
        s: &mut SampleScratch,
    ) -> Result<(), IkError> {
        let h = DIFF_STEP_S;
        let mut mid = PoseSample {
            q: std::mem::take(&mut out.q),
            base: Placement::identity(),
        };
        let r = self
            .pose_at(t, &mut mid, &mut s.tmp)
            .and_then(|_| self.pose_at(t - h, &mut s.minus, &mut s.tmp))
            .and_then(|_| self.pose_at(t + h, &mut s.plus, &mut s.tmp));
        out.q = mid.q;
        r?;
        for j in 0..out.q.len() {
            let (a, b, c) = (s.minus.q[j], out.q[j], s.plus.q[j]);
            out.qd[j] = (c - a) / (2.0 * h);
            out.qdd[j] = (c - 2.0 * b + a) / (h * h);
        }
        let f = self.frame_at(t);
        let (n, stance, tau) = (f.step, f.stance, f.tau);
        let sole = f.stance_sole;
        out.base = self.ctx.robot.base_for_fixed_link(
            &mut s.ws,
            self.ctx.feet.get(stance).sole,
            &sole,
            &out.q,
            &out.qd,
            &out.qdd,
        );
        out.t = t;
        out.step = n;
        out.stance = stance;
        out.tau = tau;
        let ss = self.spec.single_support_s();
        let (phase, desired) = support_phase(&self.ctx, &f, ss, self.spec.step_period_s);
        out.phase = phase;
        out.desired_zmp = desired;
        Ok(())
    }
}

/// How the swing leg moves in single support.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SwingPath {
    /// Its joint spline, blended into the footprint locks at both ends (the regular gait).
    Spline,
    /// A Cartesian arc from lift-off to landing (starting and stopping steps).
    Cartesian,
}

/// One step's footprints: where the stance sole stands, where the swing sole lifts off and lands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepFrame {
    /// Global step number.
    pub step: i64,
    /// The stance side.
    pub stance: Side,
    /// Time within the step, s.
    pub tau: f64,
    /// The stance sole in the world.
    pub stance_sole: Placement,
    /// Where the swing sole lifts off.
    pub liftoff: Placement,
    /// Where it lands.
    pub landing: Placement,
    /// How the swing leg moves.
    pub swing: SwingPath,
}

/// How far above its footprint the landing sole is at time `tau` of a step (s since the step's
/// start): the spec's landing clearance through single support, then lowered to 0 over the first
/// [`SET_DOWN_RATIO`] of double support (see [`set_down`]).
pub fn landing_lift(spec: &GaitSpec, tau: f64) -> f64 {
    let ss = spec.single_support_s();
    if tau < ss {
        spec.landing_clearance_m
    } else {
        set_down(spec, tau - ss)
    }
}

/// The landed sole's remaining clearance `t` seconds into the double support that follows its
/// landing: the septic smoothstep, whose first three derivatives vanish at both ends, so the set-down
/// starts without a jump in jerk. (The quintic's jerk jumps: the joint accelerations, and with them
/// the torques and the servo commands, would kink where double support begins.)
pub fn set_down(spec: &GaitSpec, t: f64) -> f64 {
    let ds = spec.step_period_s - spec.single_support_s();
    let u = (t / (SET_DOWN_RATIO * ds)).clamp(0.0, 1.0);
    let step = u * u * u * u * (35.0 - u * (84.0 - u * (70.0 - 20.0 * u)));
    spec.landing_clearance_m * (1.0 - step)
}

/// The swing sole at fraction `s` of single support on a Cartesian arc: horizontal position by
/// the quintic smoothstep, height `h 64 s^3 (1 - s)^3` (peak `h` at mid-swing); both have zero
/// velocity and acceleration at lift-off and landing, so the arc joins the fixed footprints C2.
pub fn swing_arc(from: &Placement, to: &Placement, s: f64, h: f64) -> Placement {
    let s = s.clamp(0.0, 1.0);
    let u = smoother_step(s);
    let b = s * (1.0 - s);
    Placement {
        rot: from.rot,
        pos: from.pos * (1.0 - u) + to.pos * u + Vector3::new(0.0, 0.0, 64.0 * h * b * b * b),
    }
}

/// The sole's bottom-face centre of `side` when its sole frame is at `sole`.
pub fn sole_center(ctx: &GaitContext, side: Side, sole: &Placement) -> nalgebra::Point2<f64> {
    let c = ctx.feet.get(side).corners_in_sole;
    let mid = (c[0] + c[1] + c[2] + c[3]) / 4.0;
    let p = sole.transform_point(&nalgebra::Point3::from(mid));
    nalgebra::Point2::new(p.x, p.y)
}

/// Phase and desired ZMP in the step `f`: the stance sole's centre in single support; in double
/// support moving from it to the landed sole's centre.
pub fn support_phase(ctx: &GaitContext, f: &StepFrame, ss: f64, period: f64) -> (Phase, [f64; 2]) {
    let a = sole_center(ctx, f.stance, &f.stance_sole);
    if f.tau < ss {
        let phase = match f.stance {
            Side::Left => Phase::LeftStance,
            Side::Right => Phase::RightStance,
        };
        return (phase, [a.x, a.y]);
    }
    let b = sole_center(ctx, f.stance.other(), &f.landing);
    let u = ((f.tau - ss) / (period - ss)).clamp(0.0, 1.0);
    (
        Phase::DoubleStance,
        [a.x + (b.x - a.x) * u, a.y + (b.y - a.y) * u],
    )
}

/// A C-infinity path between two poses: linear in position, geodesic in rotation.
pub fn interpolate(a: &Placement, b: &Placement, u: f64) -> Placement {
    let step: Vector3<f64> = rotation_log(&(a.rot.transpose() * b.rot)) * u;
    Placement {
        rot: a.rot * Rotation3::new(step).into_inner(),
        pos: a.pos * (1.0 - u) + b.pos * u,
    }
}

//! Sampling a motion at a time: the position-level sample (joints and base pose), the full
//! kinematic sample dynamics needs, and the per-thread scratch that turns a position-level map
//! into joint velocities and accelerations by central differences in time (the motions are C2,
//! so the differences converge) and into the base motion that keeps the stance sole fixed
//! ([`crate::model::Robot::base_for_fixed_link`]). The gait plan and the walk both sample so.

use super::context::GaitContext;
use super::setpoint::Phase;
use crate::model::{BaseState, IkError, Placement, Side, Workspace};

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

/// Time step of the central differences, s.
pub(crate) const DIFF_STEP_S: f64 = 5e-4;

/// The first and second time derivatives, by central differences, of a value that is `a`, `b`
/// and `c` at `t - DIFF_STEP_S`, `t` and `t + DIFF_STEP_S`.
pub(crate) fn central_differences(a: f64, b: f64, c: f64) -> (f64, f64) {
    let h = DIFF_STEP_S;
    ((c - a) / (2.0 * h), (c - 2.0 * b + a) / (h * h))
}

/// Scratch buffers for sampling, one per thread.
#[derive(Clone, Debug)]
pub struct SampleScratch {
    minus: PoseSample,
    plus: PoseSample,
    tmp: Vec<f64>,
    pub(crate) ws: Workspace,
}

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

    /// The joints of `out` at `t` from the position-level map `pose_at` (time, pose out, spare
    /// joint buffer), their velocities and accelerations by central differences of it at
    /// `t ± DIFF_STEP_S`; returns what `pose_at` returned at `t`. `out.q` holds the joints at
    /// `t` even when a neighbour fails.
    pub(crate) fn joint_motion<R>(
        &mut self,
        t: f64,
        out: &mut GaitSample,
        mut pose_at: impl FnMut(f64, &mut PoseSample, &mut [f64]) -> Result<R, IkError>,
    ) -> Result<R, IkError> {
        let h = DIFF_STEP_S;
        let mut mid = PoseSample {
            q: std::mem::take(&mut out.q),
            base: Placement::identity(),
        };
        let at_t = pose_at(t, &mut mid, &mut self.tmp);
        out.q = mid.q;
        let at_t = at_t?;
        pose_at(t - h, &mut self.minus, &mut self.tmp)?;
        pose_at(t + h, &mut self.plus, &mut self.tmp)?;
        for j in 0..out.q.len() {
            (out.qd[j], out.qdd[j]) =
                central_differences(self.minus.q[j], out.q[j], self.plus.q[j]);
        }
        Ok(at_t)
    }

    /// The base motion of `out` that keeps the `stance` sole fixed at `sole` while the joints
    /// move as `out` says.
    pub(crate) fn base_motion(
        &mut self,
        ctx: &GaitContext,
        stance: Side,
        sole: &Placement,
        out: &mut GaitSample,
    ) {
        out.base = ctx.robot.base_for_fixed_link(
            &mut self.ws,
            ctx.feet.get(stance).sole,
            sole,
            &out.q,
            &out.qd,
            &out.qdd,
        );
    }
}

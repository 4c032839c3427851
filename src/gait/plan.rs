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
//! exactly from the stance sole being fixed ([`crate::model::Robot::base_for_fixed_link`]); both
//! are computed in [`super::sampling`], which the walk shares.

use super::context::GaitContext;
use super::error::GaitError;
use super::footsteps::{StepFrame, SwingPath, landing_lift, support_phase, swing_arc};
use super::key_poses::KeyPoses;
use super::sampling::{GaitSample, PoseSample, SampleScratch};
use super::spec::GaitSpec;
use super::spline::{PeriodicSpline, smoother_step};
use crate::model::spatial::rotation_log;
use crate::model::{IkError, Placement, Side};
use nalgebra::{Rotation3, Vector3};
use std::sync::Arc;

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
        s.joint_motion(t, out, |t, pose, tmp| self.pose_at(t, pose, tmp))?;
        let f = self.frame_at(t);
        let (n, stance, tau) = (f.step, f.stance, f.tau);
        s.base_motion(&self.ctx, stance, &f.stance_sole, out);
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

/// A C-infinity path between two poses: linear in position, geodesic in rotation.
pub fn interpolate(a: &Placement, b: &Placement, u: f64) -> Placement {
    let step: Vector3<f64> = rotation_log(&(a.rot.transpose() * b.rot)) * u;
    Placement {
        rot: a.rot * Rotation3::new(step).into_inner(),
        pos: a.pos * (1.0 - u) + b.pos * u,
    }
}

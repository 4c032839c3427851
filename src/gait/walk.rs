//! A walk: the stand, a starting transition, the periodic gait, and a stopping transition, as
//! one C2 function of time that the walker streams and the evaluator checks before it is used.
//!
//! - Start (double support, `shift_s`): from the stand at rest, the pelvis moves by quintic
//!   Hermite interpolation to rest over the left foot, in the gait's own mid-swing posture (its
//!   apex key pose); both legs follow by inverse kinematics.
//! - First step (single support): every joint but the swing leg's moves by quintic from that rest
//!   onto the gait's state at its first heel strike (position, velocity and acceleration), the base
//!   follows from the stance sole, and the swing sole rises from beside the stance foot on a
//!   Cartesian arc to the gait's first landing. The regular gait continues from there.
//! - Stop with step `n`: the same in reverse: from the gait's state at that step's toe-off, a
//!   quintic to rest over the stance foot while the swing sole lands beside it, then a double-support
//!   quintic onto the stand at rest over the new footprints.
//!
//! Joint velocities and accelerations are central differences in time, as in
//! [`super::plan::GaitPlan::sample`] (both by [`super::sampling`]); the base motion follows from
//! the stance sole being fixed.

use super::context::GaitContext;
use super::footsteps::{StepFrame, SwingPath, set_down, sole_center, support_phase, swing_arc};
use super::plan::GaitPlan;
use super::sampling::{DIFF_STEP_S, GaitSample, PoseSample, SampleScratch, central_differences};
use super::setpoint::Phase;
use super::spline::smoother_step;
use crate::model::spatial::rotation_log;
use crate::model::{IkError, Placement, Side};
use nalgebra::{Rotation3, Vector3};
use std::sync::Arc;

/// A quintic Hermite segment: value, velocity and acceleration given at both ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quintic {
    c: [f64; 6],
}

impl Quintic {
    /// From `(p, v, a)` at time 0 to `(p, v, a)` at time `d`.
    pub fn new(p0: f64, v0: f64, a0: f64, p1: f64, v1: f64, a1: f64, d: f64) -> Quintic {
        let (d2, d3, d4, d5) = (d * d, d * d * d, d.powi(4), d.powi(5));
        let c3 =
            (20.0 * (p1 - p0) - (8.0 * v1 + 12.0 * v0) * d - (3.0 * a0 - a1) * d2) / (2.0 * d3);
        let c4 = (30.0 * (p0 - p1) + (14.0 * v1 + 16.0 * v0) * d + (3.0 * a0 - 2.0 * a1) * d2)
            / (2.0 * d4);
        let c5 = (12.0 * (p1 - p0) - 6.0 * (v1 + v0) * d - (a0 - a1) * d2) / (2.0 * d5);
        Quintic {
            c: [p0, v0, a0 / 2.0, c3, c4, c5],
        }
    }

    /// Value at `t`.
    pub fn at(&self, t: f64) -> f64 {
        let c = &self.c;
        c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))))
    }
}

/// A pose and joint state to join, with its time derivatives.
#[derive(Clone, Debug)]
struct Boundary {
    q: [Vec<f64>; 3],
    base: [[f64; 6]; 3],
}

/// Pelvis pose as six coordinates relative to `reference`: position, rotation vector.
fn coords(reference: &Placement, p: &Placement) -> [f64; 6] {
    let r = rotation_log(&(reference.rot.transpose() * p.rot));
    [p.pos.x, p.pos.y, p.pos.z, r.x, r.y, r.z]
}

fn from_coords(reference: &Placement, c: &[f64; 6]) -> Placement {
    let r = Rotation3::new(Vector3::new(c[3], c[4], c[5]));
    Placement {
        rot: reference.rot * r.into_inner(),
        pos: Vector3::new(c[0], c[1], c[2]),
    }
}

/// A quintic transition of every joint and of the pelvis coordinates.
#[derive(Clone, Debug)]
struct Transition {
    joints: Vec<Quintic>,
    base: [Quintic; 6],
    reference: Placement,
    duration: f64,
}

impl Transition {
    fn new(from: &Boundary, to: &Boundary, reference: Placement, d: f64) -> Transition {
        // From (position, velocity, acceleration) `a` to `b`.
        let join = |a: [f64; 3], b: [f64; 3]| Quintic::new(a[0], a[1], a[2], b[0], b[1], b[2], d);
        let joints = (0..from.q[0].len())
            .map(|j| {
                join(
                    from.q.each_ref().map(|v| v[j]),
                    to.q.each_ref().map(|v| v[j]),
                )
            })
            .collect();
        let base = std::array::from_fn(|k| join(from.base.map(|v| v[k]), to.base.map(|v| v[k])));
        Transition {
            joints,
            base,
            reference,
            duration: d,
        }
    }

    fn at(&self, t: f64, q: &mut [f64]) -> Placement {
        let t = t.clamp(0.0, self.duration);
        for (v, p) in q.iter_mut().zip(&self.joints) {
            *v = p.at(t);
        }
        let c: [f64; 6] = std::array::from_fn(|k| self.base[k].at(t));
        from_coords(&self.reference, &c)
    }
}

/// Which part of the walk a time falls in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Before the start: standing at the start footprints.
    Before,
    /// The starting double-support shift.
    Starting,
    /// Walking (including the first and the stopping steps).
    Walking,
    /// The stopping double-support shift.
    Stopping,
    /// After the stop: standing at the final footprints.
    Stopped,
}

/// A walk with the gait `plan`, starting at the stand whose soles are shifted by `origin_x`.
#[derive(Clone, Debug)]
pub struct Walk {
    plan: Arc<GaitPlan>,
    origin_x: f64,
    shift_s: f64,
    start_shift: Transition,
    first_step: Transition,
    stop: Option<Stop>,
}

#[derive(Clone, Debug)]
struct Stop {
    step: i64,
    last_step: Transition,
    shift: Transition,
}

impl Walk {
    /// A walk that starts from the stand (soles shifted forward by `origin_x`, m) and moves its
    /// weight for `shift_s` seconds before the first step.
    pub fn new(plan: Arc<GaitPlan>, origin_x: f64, shift_s: f64) -> Result<Walk, IkError> {
        let ctx = plan.context().clone();
        let spec = *plan.spec();
        let reference = shifted(&ctx.stand.base, origin_x);
        let stand = stand_boundary(&ctx, origin_x);
        let over_left = rest_over(&plan, Side::Left, origin_x, 0)?;
        let landing = gait_boundary(&plan, spec.single_support_s(), origin_x)?;
        Ok(Walk {
            start_shift: Transition::new(&stand, &over_left, reference, shift_s),
            first_step: Transition::new(&over_left, &landing, reference, spec.single_support_s()),
            plan,
            origin_x,
            shift_s,
            stop: None,
        })
    }

    /// The gait.
    pub fn plan(&self) -> &Arc<GaitPlan> {
        &self.plan
    }

    /// Duration of each double-support shift, s.
    pub fn shift_s(&self) -> f64 {
        self.shift_s
    }

    /// The first step at or after walk time `u` whose toe-off can begin the stop (never the
    /// first step).
    pub fn next_stop_step(&self, u: f64) -> i64 {
        let g = u - self.shift_s;
        let t = self.plan.spec().step_period_s;
        ((g / t).ceil() as i64).max(1)
    }

    /// Stop with step `n` (n >= 1): it lands beside the stance foot, then the robot settles into
    /// the stand.
    pub fn stop_at(&mut self, n: i64) -> Result<(), IkError> {
        let n = n.max(1);
        let ctx = self.plan.context().clone();
        let spec = *self.plan.spec();
        let reference = shifted(&ctx.stand.base, self.origin_x);
        let toe_off = gait_boundary(&self.plan, n as f64 * spec.step_period_s, self.origin_x)?;
        let stance = self.plan.frame_at(n as f64 * spec.step_period_s).stance;
        let rest = rest_over(&self.plan, stance, self.origin_x, n)?;
        let advance = self.origin_x + n as f64 * spec.step_length_m;
        let stand = stand_boundary(&ctx, advance);
        self.stop = Some(Stop {
            step: n,
            last_step: Transition::new(&toe_off, &rest, reference, spec.single_support_s()),
            shift: Transition::new(&rest, &stand, reference, self.shift_s),
        });
        Ok(())
    }

    /// The stop step, if a stop is planned.
    pub fn stop_step(&self) -> Option<i64> {
        self.stop.as_ref().map(|s| s.step)
    }

    /// Walk time of the stop step's toe-off, if a stop is planned.
    fn stop_start(&self) -> Option<f64> {
        let t = self.plan.spec().step_period_s;
        self.stop.as_ref().map(|s| self.shift_s + s.step as f64 * t)
    }

    /// Walk time at which the robot stands again, if a stop is planned.
    pub fn end_time(&self) -> Option<f64> {
        let ss = self.plan.spec().single_support_s();
        self.stop_start().map(|t| t + ss + self.shift_s)
    }

    /// Forward displacement when stopped, m (the stand's soles are shifted by it).
    pub fn final_origin_x(&self) -> Option<f64> {
        self.stop
            .as_ref()
            .map(|s| self.origin_x + s.step as f64 * self.plan.spec().step_length_m)
    }

    /// The stage at walk time `u`.
    pub fn stage(&self, u: f64) -> Stage {
        if u < 0.0 {
            return Stage::Before;
        }
        if u < self.shift_s {
            return Stage::Starting;
        }
        if let Some(end) = self.end_time() {
            if u >= end {
                return Stage::Stopped;
            }
            if u >= end - self.shift_s {
                return Stage::Stopping;
            }
        }
        Stage::Walking
    }

    /// The step frame of the gait at gait time `g`, with this walk's first and stop steps.
    fn frame(&self, g: f64) -> StepFrame {
        let mut f = self.plan.frame_at(g);
        let ctx = self.plan.context();
        let spec = self.plan.spec();
        if f.step == 0 {
            f.liftoff = ctx.stand.soles[f.stance.other() as usize];
            f.liftoff.pos.z = 0.0;
            f.swing = SwingPath::Cartesian;
        }
        if let Some(stop) = &self.stop
            && f.step == stop.step
        {
            f.landing = ctx.footprint(f.stance.other(), stop.step, spec);
            f.swing = SwingPath::Cartesian;
        }
        for p in [&mut f.stance_sole, &mut f.liftoff, &mut f.landing] {
            p.pos.x += self.origin_x;
        }
        f
    }

    /// Joint positions and base pose at walk time `u`; also the stance side and its sole.
    pub fn pose_at(
        &self,
        u: f64,
        out: &mut PoseSample,
        tmp: &mut [f64],
    ) -> Result<(Side, Placement), IkError> {
        let ctx = self.plan.context();
        let ss = self.plan.spec().single_support_s();
        match self.stage(u) {
            Stage::Before => {
                out.base = self.start_shift.at(0.0, &mut out.q);
                Ok((Side::Left, self.stand_sole(Side::Left, self.origin_x)))
            }
            Stage::Starting => {
                out.base = self.start_shift.at(u, &mut out.q);
                self.solve_both(ctx, self.origin_x, [0.0; 2], out)?;
                Ok((Side::Left, self.stand_sole(Side::Left, self.origin_x)))
            }
            Stage::Walking => {
                let g = u - self.shift_s;
                let f = self.frame(g);
                let special = if f.step == 0 && f.tau < ss {
                    Some((&self.first_step, f.tau))
                } else {
                    match &self.stop {
                        Some(stop) if f.step == stop.step && f.tau < ss => {
                            Some((&stop.last_step, f.tau))
                        }
                        _ => None,
                    }
                };
                match special {
                    Some((tr, tau)) => self.transition_step(tr, tau, &f, out)?,
                    None => self.plan.pose_in_frame(g, &f, out, tmp)?,
                }
                Ok((f.stance, f.stance_sole))
            }
            Stage::Stopping | Stage::Stopped => {
                let stop = self
                    .stop
                    .as_ref()
                    .expect("a stage after the stop has a stop");
                let t0 = self.end_time().unwrap_or(u) - self.shift_s;
                out.base = stop.shift.at(u - t0, &mut out.q);
                let advance = self.final_origin_x().unwrap_or(self.origin_x);
                let stance = self
                    .plan
                    .frame_at(stop.step as f64 * self.plan.spec().step_period_s)
                    .stance;
                // The closing step's sole arrived at its clearance: set it down as a step's is.
                let mut lift = [0.0; 2];
                lift[stance.other() as usize] = set_down(self.plan.spec(), u - t0);
                self.solve_both(ctx, advance, lift, out)?;
                Ok((stance, self.stand_sole(stance, advance)))
            }
        }
    }

    /// A single-support step driven by a joint quintic: the base from the stance sole, the swing
    /// sole on its Cartesian arc.
    fn transition_step(
        &self,
        tr: &Transition,
        tau: f64,
        f: &StepFrame,
        out: &mut PoseSample,
    ) -> Result<(), IkError> {
        let ctx = self.plan.context();
        let spec = self.plan.spec();
        tr.at(tau, &mut out.q);
        out.base = ctx.base_from_sole(f.stance, &f.stance_sole, &out.q);
        let mut landing = f.landing;
        landing.pos.z += spec.landing_clearance_m;
        let foot = swing_arc(
            &f.liftoff,
            &landing,
            tau / spec.single_support_s(),
            spec.step_height_m,
        );
        ctx.solve_leg(f.stance.other(), &out.base, &foot, &mut out.q)
    }

    fn stand_sole(&self, side: Side, x: f64) -> Placement {
        let mut p = self.plan.context().stand.soles[side as usize];
        p.pos.x += x;
        p.pos.z = 0.0;
        p
    }

    /// Both legs by IK onto the stand's soles shifted by `x`, each `lift[side]` above the floor.
    fn solve_both(
        &self,
        ctx: &GaitContext,
        x: f64,
        lift: [f64; 2],
        out: &mut PoseSample,
    ) -> Result<(), IkError> {
        for s in Side::BOTH {
            let mut sole = self.stand_sole(s, x);
            sole.pos.z += lift[s as usize];
            ctx.solve_leg(s, &out.base, &sole, &mut out.q)?;
        }
        Ok(())
    }

    /// The full sample at walk time `u` (joints, derivatives, base motion, phase, desired ZMP).
    pub fn sample(
        &self,
        u: f64,
        out: &mut GaitSample,
        s: &mut SampleScratch,
    ) -> Result<(), IkError> {
        let (stance, sole) = s.joint_motion(u, out, |u, pose, tmp| self.pose_at(u, pose, tmp))?;
        s.base_motion(self.plan.context(), stance, &sole, out);
        out.t = u;
        out.stance = stance;
        let (phase, desired) = self.phase_at(u, stance);
        out.phase = phase;
        out.desired_zmp = desired;
        let g = u - self.shift_s;
        out.step = self.plan.frame_at(g).step;
        out.tau = self.plan.frame_at(g).tau;
        Ok(())
    }

    fn phase_at(&self, u: f64, stance: Side) -> (Phase, [f64; 2]) {
        let ctx = self.plan.context();
        let spec = self.plan.spec();
        let centre = |x: f64| {
            let a = sole_center(ctx, Side::Left, &self.stand_sole(Side::Left, x));
            let b = sole_center(ctx, Side::Right, &self.stand_sole(Side::Right, x));
            [(a.x + b.x) / 2.0, (a.y + b.y) / 2.0]
        };
        let lerp = |a: [f64; 2], b: nalgebra::Point2<f64>, w: f64| {
            [a[0] + (b.x - a[0]) * w, a[1] + (b.y - a[1]) * w]
        };
        match self.stage(u) {
            Stage::Before => (Phase::DoubleStance, centre(self.origin_x)),
            Stage::Starting => {
                let w = smoother_step(u / self.shift_s);
                let left =
                    sole_center(ctx, Side::Left, &self.stand_sole(Side::Left, self.origin_x));
                (Phase::DoubleStance, lerp(centre(self.origin_x), left, w))
            }
            Stage::Walking => {
                let f = self.frame(u - self.shift_s);
                support_phase(ctx, &f, spec.single_support_s(), spec.step_period_s)
            }
            Stage::Stopping | Stage::Stopped => {
                let x = self.final_origin_x().unwrap_or(self.origin_x);
                let t0 = self.end_time().unwrap_or(u) - self.shift_s;
                let w = smoother_step((u - t0) / self.shift_s);
                let c = centre(x);
                let own = sole_center(ctx, stance, &self.stand_sole(stance, x));
                let from = [own.x, own.y];
                (
                    Phase::DoubleStance,
                    [
                        from[0] + (c[0] - from[0]) * w,
                        from[1] + (c[1] - from[1]) * w,
                    ],
                )
            }
        }
    }
}

fn shifted(p: &Placement, x: f64) -> Placement {
    let mut p = *p;
    p.pos.x += x;
    p
}

/// At rest over the `stance` foot standing on footprint `n` (shifted by `x`), in the gait's apex
/// posture: the stance leg as in the apex key pose (mirrored for the right foot), the swing sole on
/// the floor beside the stance foot.
fn rest_over(plan: &GaitPlan, stance: Side, x: f64, n: i64) -> Result<Boundary, IkError> {
    let ctx = plan.context();
    let spec = plan.spec();
    let dof = ctx.robot.dof();
    let apex = &plan.key_poses().poses[1];
    let mut q = if stance == Side::Left {
        apex.clone()
    } else {
        ctx.mirror.mirrored(apex)
    };
    let sole = shifted(&ctx.footprint(stance, n, spec), x);
    let base = ctx.base_from_sole(stance, &sole, &q);
    let beside = shifted(&ctx.footprint(stance.other(), n, spec), x);
    ctx.solve_leg(stance.other(), &base, &beside, &mut q)?;
    // Hold the arms and other joints at the stand's nominal.
    let legs: Vec<usize> = Side::BOTH
        .iter()
        .flat_map(|s| ctx.leg_joints(*s).to_vec())
        .collect();
    for (j, v) in q.iter_mut().enumerate() {
        if !legs.contains(&j) {
            *v = ctx.stand.q[j];
        }
    }
    Ok(Boundary {
        q: [q, vec![0.0; dof], vec![0.0; dof]],
        base: [coords(&ctx.stand.base, &base), [0.0; 6], [0.0; 6]],
    })
}

/// The stand at rest with its soles shifted forward by `x`.
fn stand_boundary(ctx: &GaitContext, x: f64) -> Boundary {
    let n = ctx.robot.dof();
    let reference = shifted(&ctx.stand.base, x);
    Boundary {
        q: [ctx.stand.q.clone(), vec![0.0; n], vec![0.0; n]],
        base: [coords(&reference, &reference), [0.0; 6], [0.0; 6]],
    }
}

/// The regular gait's state at gait time `g`, shifted by `x`, with derivatives by central
/// differences (the gait is C2 there).
fn gait_boundary(plan: &GaitPlan, g: f64, x: f64) -> Result<Boundary, IkError> {
    let ctx = plan.context();
    let n = ctx.robot.dof();
    let reference = shifted(&ctx.stand.base, x);
    let mut poses: Vec<PoseSample> = (0..3)
        .map(|_| PoseSample {
            q: vec![0.0; n],
            base: Placement::identity(),
        })
        .collect();
    let mut tmp = vec![0.0; n];
    for (k, dt) in [-DIFF_STEP_S, 0.0, DIFF_STEP_S].iter().enumerate() {
        plan.pose_at(g + dt, &mut poses[k], &mut tmp)?;
        poses[k].base.pos.x += x;
    }
    let c: Vec<[f64; 6]> = poses.iter().map(|p| coords(&reference, &p.base)).collect();
    let (qd, qdd) = (0..n)
        .map(|j| central_differences(poses[0].q[j], poses[1].q[j], poses[2].q[j]))
        .unzip();
    let base_d: [(f64, f64); 6] =
        std::array::from_fn(|k| central_differences(c[0][k], c[1][k], c[2][k]));
    Ok(Boundary {
        q: [poses[1].q.clone(), qd, qdd],
        base: [c[1], base_d.map(|(v, _)| v), base_d.map(|(_, a)| a)],
    })
}

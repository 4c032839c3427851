//! One step's footprints and what moves between them: where the stance sole stands and the swing
//! sole lifts off and lands ([`StepFrame`]), the swing sole's Cartesian arc, its landing clearance
//! and set-down, and the support phase with the desired ZMP (the stance sole's centre, moving to
//! the landed sole's in double support).

use super::context::GaitContext;
use super::setpoint::Phase;
use super::spec::GaitSpec;
use super::spline::smoother_step;
use crate::model::{Placement, Side};
use nalgebra::{Point2, Point3, Vector3};

/// Fraction of double support over which the landed sole is set down from its clearance.
pub const SET_DOWN_RATIO: f64 = 0.5;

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
pub fn sole_center(ctx: &GaitContext, side: Side, sole: &Placement) -> Point2<f64> {
    let c = ctx.feet.get(side).corners_in_sole;
    let mid = (c[0] + c[1] + c[2] + c[3]) / 4.0;
    let p = sole.transform_point(&Point3::from(mid));
    Point2::new(p.x, p.y)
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

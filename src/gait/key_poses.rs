//! The three key poses of a step (toe-off, swing apex, heel strike) that the optimiser chooses:
//! the decision vector they are read from and written to (the stance leg's joints), their repair
//! (the swing leg placed by inverse kinematics on its footprints and apex), and a first guess
//! from a linear inverted pendulum.

use super::context::GaitContext;
use super::error::GaitError;
use super::spec::GaitSpec;
use crate::model::{Placement, Side};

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
            place_swing(ctx, spec, k, &base, q, "key pose")?;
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
            place_swing(ctx, spec, k, &base, q, "initial key pose")?;
        }
        Ok(KeyPoses { poses })
    }
}

const KEY_NAMES: [&str; 3] = ["lift-off footprint", "apex", "landing footprint"];

/// Place the swing (right) leg of key pose `k` (joints `q`, base at `base`) on its target by
/// inverse kinematics; `label` names the pose in the error.
fn place_swing(
    ctx: &GaitContext,
    spec: &GaitSpec,
    k: usize,
    base: &Placement,
    q: &mut [f64],
    label: &str,
) -> Result<(), GaitError> {
    let target = swing_target(ctx, spec, k);
    ctx.solve_leg(Side::Right, base, &target, q)
        .map_err(|source| GaitError::Ik {
            what: format!("{label} {k}: swing leg to its {}", KEY_NAMES[k]),
            source,
        })
}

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

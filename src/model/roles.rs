//! The robot's roles: which joints make up each leg, which joints mirror each other, which links
//! are the sole frames, and the sole rectangle when the feet carry no collision box. The gait finds
//! everything it needs about a robot through these, so a URDF with its own names (written from CAD:
//! `l_hip_yaw`, `r_ank_roll`, mesh collisions) loads as well as the checked-in ones. The defaults
//! are the names of `urdf/robo_erectus.urdf`; [`RobotRoles::conventional`] is the same convention
//! applied to any URDF that follows it (a planar leg simply has fewer joints).
//!
//! Errors name the role as the params file spells it (`robot.left_leg[3]`, `robot.mirror[2][1]`).

use super::error::ModelError;
use super::feet::Side;
use super::robot::Robot;
use serde::{Deserialize, Serialize};

/// What each of a leg's six slots holds, root first.
pub const LEG_SLOTS: [&str; 6] = [
    "hip yaw",
    "hip roll",
    "hip pitch",
    "knee",
    "ankle pitch",
    "ankle roll",
];

/// Index of the hip roll joint in a leg's slots.
pub const HIP_ROLL: usize = 1;

/// Index of the knee joint in a leg's slots.
pub const KNEE: usize = 3;

/// A leg: one joint name per slot of [`LEG_SLOTS`], `None` where the leg has no such joint.
pub type LegRoles = [Option<String>; 6];

/// The sole as a rectangle in the sole frame's xy plane, for feet whose collision geometry is not
/// a box (a mesh), or to override the box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoleRectangle {
    /// Extent along the sole frame's x (forward), m.
    pub length_m: f64,
    /// Extent along the sole frame's y (sideways), m.
    pub width_m: f64,
    /// The rectangle's centre in the left sole frame `[x, y]`, m; the right sole's is its mirror
    /// image `[x, -y]`.
    pub center_m: [f64; 2],
}

impl SoleRectangle {
    /// The centre's y in the sole frame of `side`.
    pub fn center_y(&self, side: Side) -> f64 {
        match side {
            Side::Left => self.center_m[1],
            Side::Right => -self.center_m[1],
        }
    }

    /// The four corners in the sole frame of `side` (z = 0), in the order of a box's bottom face
    /// (x varies fastest, minus first).
    pub fn corners(&self, side: Side) -> [[f64; 3]; 4] {
        let (hx, hy) = (self.length_m * 0.5, self.width_m * 0.5);
        let cy = self.center_y(side);
        [0, 1, 2, 3].map(|i| {
            let sx = if i & 1 == 0 { -hx } else { hx };
            let sy = if i & 2 == 0 { -hy } else { hy };
            [sx + self.center_m[0], sy + cy, 0.0]
        })
    }
}

/// The robot's roles (the `robot` section of the params file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotRoles {
    /// The left leg's joints by slot: hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle
    /// roll; `~` for a slot the leg lacks. They must be the joints from the root to the left sole.
    pub left_leg: LegRoles,
    /// The right leg's, likewise.
    pub right_leg: LegRoles,
    /// The left sole frame (a link whose xy plane is the sole, z up out of the floor).
    pub left_sole: String,
    /// The right sole frame.
    pub right_sole: String,
    /// Mirror pairs `[left joint, right joint]`: every joint that has a partner on the other side,
    /// the legs slot by slot among them; a joint in no pair is its own mirror image (waist, head).
    /// The sign of each mirrored angle comes from the joints' axes.
    pub mirror: Vec<[String; 2]>,
    /// The shoulder joint that swings the left arm in counter-phase (`~`: none).
    pub left_arm_swing: Option<String>,
    /// The right one.
    pub right_arm_swing: Option<String>,
    /// The sole rectangle, used for both feet instead of the foot link's collision box; needed
    /// when a foot has no box collision (`~`: the box's bottom face).
    pub sole_rectangle: Option<SoleRectangle>,
}

/// The joints of a conventionally named leg, without the side prefix.
const LEG_JOINTS: [&str; 6] = [
    "hip_yaw",
    "hip_roll",
    "hip_pitch",
    "knee",
    "ankle_pitch",
    "ankle_roll",
];

/// The arm joints of `urdf/robo_erectus.urdf`, without the side prefix.
const ARM_JOINTS: [&str; 4] = [
    "shoulder_pitch",
    "shoulder_roll",
    "elbow_yaw",
    "elbow_pitch",
];

/// The conventionally named leg of `side`: `<side>_hip_yaw` ... `<side>_ankle_roll`.
fn named_leg(side: Side) -> LegRoles {
    LEG_JOINTS.map(|j| Some(format!("{}_{j}", side.prefix())))
}

impl Default for RobotRoles {
    /// The names of `urdf/robo_erectus.urdf`.
    fn default() -> Self {
        let mirror = LEG_JOINTS
            .iter()
            .chain(ARM_JOINTS.iter())
            .map(|j| [format!("left_{j}"), format!("right_{j}")])
            .collect();
        RobotRoles {
            left_leg: named_leg(Side::Left),
            right_leg: named_leg(Side::Right),
            left_sole: "left_sole".into(),
            right_sole: "right_sole".into(),
            mirror,
            left_arm_swing: Some("left_shoulder_pitch".into()),
            right_arm_swing: Some("right_shoulder_pitch".into()),
            sole_rectangle: None,
        }
    }
}

/// An error naming the role `field` of the `robot` section.
fn role_error(field: impl Into<String>, problem: impl Into<String>) -> ModelError {
    ModelError::Role {
        role: field.into(),
        problem: problem.into(),
    }
}

impl RobotRoles {
    /// The convention of the checked-in URDFs applied to `robot`: joints `left_<x>` and
    /// `right_<x>` (a leg's slots left empty where the URDF has no such joint, as in the planar
    /// `re_sagittal7.urdf`), every `left_<x>` joint mirrored by `right_<x>`, soles `left_sole` and
    /// `right_sole`, the arms swung by `<side>_shoulder_pitch` when there is one. What the gait
    /// uses when the params file has no `robot` section.
    pub fn conventional(robot: &Robot) -> RobotRoles {
        let has = |n: &String| robot.joint_index(n).is_some();
        let leg = |side: Side| named_leg(side).map(|slot| slot.filter(has));
        // Every `left_<x>` with its `right_<x>`, and a `right_<x>` without a `left_<x>` too, so
        // that the check names the missing partner.
        let names = robot.joint_names();
        let mirror = names
            .iter()
            .filter_map(|n| {
                if let Some(rest) = n.strip_prefix("left_") {
                    Some([n.clone(), format!("right_{rest}")])
                } else {
                    n.strip_prefix("right_")
                        .map(|rest| [format!("left_{rest}"), n.clone()])
                        .filter(|[l, _]| !names.contains(l))
                }
            })
            .collect();
        let arm = |side: &str| Some(format!("{side}_shoulder_pitch")).filter(has);
        RobotRoles {
            left_leg: leg(Side::Left),
            right_leg: leg(Side::Right),
            mirror,
            left_arm_swing: arm("left"),
            right_arm_swing: arm("right"),
            ..RobotRoles::default()
        }
    }

    /// The leg of `side`.
    pub fn leg(&self, side: Side) -> &LegRoles {
        match side {
            Side::Left => &self.left_leg,
            Side::Right => &self.right_leg,
        }
    }

    /// The sole frame's link name of `side`.
    pub fn sole(&self, side: Side) -> &str {
        match side {
            Side::Left => &self.left_sole,
            Side::Right => &self.right_sole,
        }
    }

    /// The arm-swing joint of `side`, if any.
    pub fn arm_swing(&self, side: Side) -> Option<&str> {
        match side {
            Side::Left => self.left_arm_swing.as_deref(),
            Side::Right => self.right_arm_swing.as_deref(),
        }
    }

    /// The index of the joint in `slot` of the leg of `side`, if the leg has one and the robot
    /// has it.
    pub fn leg_joint(&self, robot: &Robot, side: Side, slot: usize) -> Option<usize> {
        self.leg(side)[slot]
            .as_deref()
            .and_then(|n| robot.joint_index(n))
    }

    /// The link index of the sole frame of `side`, or an error naming the role.
    pub fn sole_link(&self, robot: &Robot, side: Side) -> Result<usize, ModelError> {
        let name = self.sole(side);
        robot.link_index(name).ok_or_else(|| {
            role_error(
                format!("{}_sole", side.prefix()),
                format!("link '{name}' is not in the URDF"),
            )
        })
    }

    /// Check the roles against `robot`: every named joint and link is in the URDF, each leg is
    /// the chain of joints from the root to its sole, no joint has two roles, and the mirror pairs
    /// pair the legs slot by slot. The error names the role.
    pub fn check(&self, robot: &Robot) -> Result<(), ModelError> {
        let joint = |field: String, name: &str| {
            robot
                .joint_index(name)
                .ok_or_else(|| role_error(field, format!("joint '{name}' is not in the URDF")))
        };
        let mut leg_joint_of: Vec<Option<String>> = vec![None; robot.dof()];
        for side in Side::BOTH {
            let field = format!("{}_leg", side.prefix());
            let sole = self.sole_link(robot, side)?;
            let mut listed = Vec::new();
            for (k, slot) in self.leg(side).iter().enumerate() {
                let Some(name) = slot else { continue };
                let at = format!("{field}[{k}]");
                let j = joint(at.clone(), name)?;
                if let Some(other) = &leg_joint_of[j] {
                    return Err(role_error(
                        at,
                        format!("joint '{name}' is already robot.{other}"),
                    ));
                }
                leg_joint_of[j] = Some(at);
                listed.push(j);
            }
            let chain = robot.chain_joints(sole);
            if chain != listed {
                let names = |js: &[usize]| {
                    js.iter()
                        .map(|&j| robot.joints()[j].name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                return Err(role_error(
                    field,
                    format!(
                        "lists [{}] but the joints from the root to the sole '{}' are [{}]",
                        names(&listed),
                        self.sole(side),
                        names(&chain)
                    ),
                ));
            }
        }
        let mut paired: Vec<Option<usize>> = vec![None; robot.dof()];
        let mut partner: Vec<Option<usize>> = vec![None; robot.dof()];
        for (i, [l, r]) in self.mirror.iter().enumerate() {
            let a = joint(format!("mirror[{i}][0]"), l)?;
            let b = joint(format!("mirror[{i}][1]"), r)?;
            if a == b {
                return Err(role_error(
                    format!("mirror[{i}]"),
                    format!("pairs joint '{l}' with itself (a joint in no pair is its own image)"),
                ));
            }
            for (j, name) in [(a, l), (b, r)] {
                if let Some(k) = paired[j] {
                    return Err(role_error(
                        format!("mirror[{i}]"),
                        format!("joint '{name}' is already paired in robot.mirror[{k}]"),
                    ));
                }
                paired[j] = Some(i);
            }
            partner[a] = Some(b);
            partner[b] = Some(a);
        }
        for (k, slot) in LEG_SLOTS.iter().enumerate() {
            let (l, r) = (
                self.leg_joint(robot, Side::Left, k),
                self.leg_joint(robot, Side::Right, k),
            );
            let ok = match (l, r) {
                (Some(a), Some(b)) => partner[a] == Some(b),
                (None, None) => true,
                _ => false,
            };
            if !ok {
                let show = |j: Option<usize>| {
                    j.map_or("none".to_string(), |j| {
                        format!("'{}'", robot.joints()[j].name)
                    })
                };
                return Err(role_error(
                    "mirror",
                    format!(
                        "the {} joints of the legs, left_leg[{k}] {} and right_leg[{k}] {}, \
                         must be a mirror pair",
                        slot,
                        show(l),
                        show(r)
                    ),
                ));
            }
        }
        for side in Side::BOTH {
            if let Some(name) = self.arm_swing(side) {
                joint(format!("{}_arm_swing", side.prefix()), name)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Feet;

    fn robot(file: &str) -> Robot {
        Robot::from_urdf_file(format!("{}/urdf/{file}", env!("CARGO_MANIFEST_DIR"))).unwrap()
    }

    #[test]
    fn the_defaults_are_robo_erectus_names() {
        let r = robot("robo_erectus.urdf");
        assert_eq!(RobotRoles::conventional(&r), RobotRoles::default());
        RobotRoles::default().check(&r).expect("fits");
        let knee = RobotRoles::default().leg_joint(&r, Side::Right, KNEE);
        assert_eq!(knee, r.joint_index("right_knee"));
    }

    #[test]
    fn a_rectangle_like_the_box_gives_the_same_corners() {
        let r = robot("robo_erectus.urdf");
        let boxed = Feet::find(&r, &RobotRoles::default()).expect("boxes");
        let roles = RobotRoles {
            sole_rectangle: Some(SoleRectangle {
                length_m: 0.13,
                width_m: 0.08,
                center_m: [0.01, 0.0],
            }),
            ..RobotRoles::default()
        };
        let rect = Feet::find(&r, &roles).expect("rectangle");
        for s in Side::BOTH {
            let bits = |f: &Feet| {
                f.get(s)
                    .corners_in_sole
                    .map(|c| c.map(f64::to_bits).as_slice().to_vec())
            };
            assert_eq!(bits(&boxed), bits(&rect), "{s:?}");
            assert_eq!(rect.get(s).sole_size(), (0.13, 0.08));
        }
    }

    #[test]
    fn the_rectangle_centre_is_mirrored_on_the_right() {
        let rect = SoleRectangle {
            length_m: 0.2,
            width_m: 0.1,
            center_m: [0.02, 0.01],
        };
        let (l, r) = (rect.corners(Side::Left), rect.corners(Side::Right));
        let centre = |c: &[[f64; 3]; 4]| {
            let n = c.len() as f64;
            (
                c.iter().map(|p| p[0]).sum::<f64>() / n,
                c.iter().map(|p| p[1]).sum::<f64>() / n,
            )
        };
        let (cl, cr) = (centre(&l), centre(&r));
        assert!(
            (cl.0 - 0.02).abs() < 1e-15 && (cl.1 - 0.01).abs() < 1e-15,
            "{cl:?}"
        );
        assert!(
            (cr.0 - 0.02).abs() < 1e-15 && (cr.1 + 0.01).abs() < 1e-15,
            "{cr:?}"
        );
        assert!(l.iter().chain(&r).all(|p| p[2] == 0.0));
    }

    #[test]
    fn mirror_and_arm_roles_are_checked() {
        let r = robot("robo_erectus.urdf");
        let mut roles = RobotRoles::default();
        roles.mirror.retain(|[l, _]| l != "left_elbow_pitch");
        roles.check(&r).expect("an arm joint may be its own image");
        roles
            .mirror
            .push(["left_elbow_pitch".into(), "left_elbow_pitch".into()]);
        let e = roles.check(&r).expect_err("a self pair").to_string();
        assert!(e.contains("robot.mirror[9]") && e.contains("itself"), "{e}");
        roles.left_arm_swing = Some("left_shoulder_pich".into());
        roles.mirror.pop();
        let e = roles.check(&r).expect_err("no such joint").to_string();
        assert!(
            e.contains("robot.left_arm_swing: joint 'left_shoulder_pich'"),
            "{e}"
        );
    }
}

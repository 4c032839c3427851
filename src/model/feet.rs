//! The feet: for each side, the sole frame (the link the robot's roles name, `left_sole` by
//! default), the foot link that carries it, and the sole: the bottom face of the foot's collision
//! box, or the roles' sole rectangle (a foot whose collision is a mesh). The support polygon of
//! the feet on the floor is built from those faces.

use super::error::ModelError;
use super::kinematics::Workspace;
use super::robot::{CollisionBox, Robot};
use super::roles::RobotRoles;
use super::spatial::Placement;
use super::zmp::ConvexPolygon;
use nalgebra::{Matrix3, Point2, Point3, Vector3};

/// Left or right.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The robot's left (+y).
    Left,
    /// The robot's right (-y).
    Right,
}

impl Side {
    /// The other side.
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// `"left"` or `"right"`, as in the roles' names (`left_leg`, `right_sole`).
    pub fn prefix(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    /// Both sides, left first.
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];
}

/// One foot.
#[derive(Clone, Debug)]
pub struct Foot {
    /// Which side.
    pub side: Side,
    /// The sole frame's link index.
    pub sole: usize,
    /// The link carrying the sole frame (the foot).
    pub foot: usize,
    /// The sole as a box in the foot link's frame: the foot's collision box, or for a sole
    /// rectangle a box of zero height on the sole plane.
    pub sole_box: CollisionBox,
    /// The four bottom corners of the box in the sole frame (z should be about 0).
    pub corners_in_sole: [Vector3<f64>; 4],
}

impl Foot {
    /// Find the sole frame of `side` the roles name, and its sole: the roles' sole rectangle when
    /// given, else the bottom face of the foot's first collision box.
    pub fn find(robot: &Robot, roles: &RobotRoles, side: Side) -> Result<Foot, ModelError> {
        let sole = roles.sole_link(robot, side)?;
        let foot = robot.links()[sole].parent.unwrap_or(0);
        let link = &robot.links()[foot];
        let sole_in_foot = robot.links()[sole]
            .joint
            .as_ref()
            .map(|j| j.placement(0.0))
            .unwrap_or_default();
        let (sole_box, corners_in_sole) = match (&roles.sole_rectangle, link.boxes.first()) {
            (Some(r), _) => {
                let centre = Placement {
                    rot: Matrix3::identity(),
                    pos: Vector3::new(r.center_m[0], r.center_y(side), 0.0),
                };
                let b = CollisionBox {
                    origin: sole_in_foot.compose(&centre),
                    size: Vector3::new(r.length_m, r.width_m, 0.0),
                };
                (b, r.corners(side).map(Vector3::from))
            }
            (None, Some(b)) => {
                let foot_in_sole = sole_in_foot.inverse();
                let mut corners = b.corners();
                corners.sort_by(|a, b| a.z.total_cmp(&b.z));
                let mut bottom = [Vector3::zeros(); 4];
                for (o, c) in bottom.iter_mut().zip(corners.iter()) {
                    *o = foot_in_sole.transform_point(&Point3::from(*c)).coords;
                }
                (*b, bottom)
            }
            (None, None) => {
                return Err(ModelError::NoSole {
                    link: link.name.clone(),
                    sole: robot.links()[sole].name.clone(),
                });
            }
        };
        Ok(Foot {
            side,
            sole,
            foot,
            sole_box,
            corners_in_sole,
        })
    }

    /// Sole length (x) and width (y), m.
    pub fn sole_size(&self) -> (f64, f64) {
        let xs = self.corners_in_sole.iter().map(|c| c.x);
        let ys = self.corners_in_sole.iter().map(|c| c.y);
        let span = |it: &mut dyn Iterator<Item = f64>| {
            let (lo, hi) = it.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(v), h.max(v))
            });
            hi - lo
        };
        (span(&mut xs.clone()), span(&mut ys.clone()))
    }

    /// The sole's corners in the world, from the last kinematics pass.
    pub fn corners_world(&self, ws: &Workspace) -> [Point3<f64>; 4] {
        let pose = ws.link_placement(self.sole);
        self.corners_in_sole
            .map(|c| pose.transform_point(&Point3::from(c)))
    }

    /// The centre of the sole's bottom face, in the world.
    pub fn sole_center_world(&self, ws: &Workspace) -> Point3<f64> {
        let c = self.corners_world(ws);
        Point3::from((c[0].coords + c[1].coords + c[2].coords + c[3].coords) / 4.0)
    }
}

/// Both feet of a robot.
#[derive(Clone, Debug)]
pub struct Feet {
    /// Left then right.
    pub feet: [Foot; 2],
}

impl Feet {
    /// Find both feet by the robot's roles.
    pub fn find(robot: &Robot, roles: &RobotRoles) -> Result<Feet, ModelError> {
        Ok(Feet {
            feet: [
                Foot::find(robot, roles, Side::Left)?,
                Foot::find(robot, roles, Side::Right)?,
            ],
        })
    }

    /// One foot.
    pub fn get(&self, side: Side) -> &Foot {
        &self.feet[side as usize]
    }

    /// The support polygon of the feet in `contact` (from the last kinematics pass).
    pub fn support_polygon(&self, ws: &Workspace, contact: &[Side]) -> ConvexPolygon {
        let pts: Vec<Point2<f64>> = contact
            .iter()
            .flat_map(|s| self.get(*s).corners_world(ws))
            .map(|p| Point2::new(p.x, p.y))
            .collect();
        ConvexPolygon::hull(&pts)
    }
}

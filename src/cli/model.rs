//! `re-gait model [URDF]`: a summary of the robot model.

use anyhow::Result;
use re_gait::model::{Feet, Placement, Robot, RobotRoles};
use std::path::Path;

/// Load `path`, or the embedded default.
pub fn load_robot(path: Option<&Path>) -> Result<Robot> {
    Ok(re_gait::app::pipeline::load_robot(path)?)
}

/// Print the summary; the feet are found by the checked-in names ([`RobotRoles::conventional`]).
pub fn run(path: Option<&Path>) -> Result<()> {
    let robot = load_robot(path)?;
    let feet = Feet::find(&robot, &RobotRoles::conventional(&robot))?;
    let q = vec![0.0; robot.dof()];
    let mut ws = robot.workspace();
    robot.forward_kinematics(&mut ws, &Placement::identity(), &q);
    // Stand the robot on its soles at the zero pose: shift so the lowest sole is at z = 0.
    let sole_z = feet
        .get(re_gait::model::Side::Left)
        .sole_center_world(&ws)
        .z;
    let mut base = Placement::identity();
    base.pos.z = -sole_z;
    robot.forward_kinematics(&mut ws, &base, &q);
    println!("robot {} ({} actuated joints)", robot.name(), robot.dof());
    println!(
        "{:>3}  {:<22} {:>8} {:>8} {:>9} {:>8}",
        "#", "joint", "lower", "upper", "vel", "effort"
    );
    for (i, j) in robot.joints().iter().enumerate() {
        let l = j.limits;
        println!(
            "{i:>3}  {:<22} {:>8.3} {:>8.3} {:>9.3} {:>8.3}",
            j.name, l.lower, l.upper, l.velocity, l.effort
        );
    }
    println!("total mass      {:.4} kg", robot.total_mass());
    println!("standing height {:.4} m", standing_height(&robot, &ws));
    let com = robot.center_of_mass(&ws);
    println!(
        "centre of mass  ({:.4}, {:.4}, {:.4}) m at the zero pose, soles on the floor",
        com.x, com.y, com.z
    );
    for foot in &feet.feet {
        let (len, wid) = foot.sole_size();
        let c = foot.sole_center_world(&ws);
        println!(
            "{} sole      {:.3} m x {:.3} m, centre ({:.4}, {:.4})",
            foot.side.prefix(),
            len,
            wid,
            c.x,
            c.y
        );
    }
    Ok(())
}

fn standing_height(robot: &Robot, ws: &re_gait::model::Workspace) -> f64 {
    let mut top = f64::NEG_INFINITY;
    for (i, link) in robot.links().iter().enumerate() {
        for b in &link.boxes {
            for c in b.corners() {
                let p = ws
                    .link_placement(i)
                    .transform_point(&nalgebra::Point3::from(c));
                top = top.max(p.z);
            }
        }
    }
    top
}

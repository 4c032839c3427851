//! `trajectory.csv`: one row per sample, with the columns DESIGN.md section 3 fixes:
//! `t, phase, base_x, base_y, base_z, base_qw, base_qx, base_qy, base_qz`, one column per actuated
//! joint (rad) named as in the URDF, `zmp_x, zmp_y, com_x, com_y, com_z`, then `tau_<joint>` (N m,
//! the actuator torque), and after them `cmd_<joint>` (rad): the servo command the node streams for
//! that sample, the planned angle plus the servo model's give under load (equal to the angle when
//! the model is off; see [`super::actuator`]). A servo replaying the file takes the `cmd_` columns.

use super::evaluate::SampleRecord;
use std::fmt::Write;

/// The header row.
pub fn csv_header(joint_names: &[String]) -> String {
    let mut h = String::from("t,phase,base_x,base_y,base_z,base_qw,base_qx,base_qy,base_qz");
    for n in joint_names {
        let _ = write!(h, ",{n}");
    }
    h.push_str(",zmp_x,zmp_y,com_x,com_y,com_z");
    for n in joint_names {
        let _ = write!(h, ",tau_{n}");
    }
    for n in joint_names {
        let _ = write!(h, ",cmd_{n}");
    }
    h
}

/// The whole CSV text.
pub fn trajectory_csv(joint_names: &[String], records: &[SampleRecord]) -> String {
    let mut out = csv_header(joint_names);
    out.push('\n');
    for r in records {
        let s = &r.sample;
        let iso = s.base.pose.to_isometry();
        let q = iso.rotation.into_inner();
        let p = iso.translation.vector;
        let _ = write!(
            out,
            "{:.6},{},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9}",
            s.t, s.phase as u8, p.x, p.y, p.z, q.w, q.i, q.j, q.k
        );
        for v in &s.q {
            let _ = write!(out, ",{v:.9}");
        }
        let _ = write!(
            out,
            ",{:.9},{:.9},{:.9},{:.9},{:.9}",
            r.zmp.x, r.zmp.y, r.com.x, r.com.y, r.com.z
        );
        for v in r.tau.iter().chain(&r.command) {
            let _ = write!(out, ",{v:.9}");
        }
        out.push('\n');
    }
    out
}

//! Loading a robot from URDF: the only module that sees `urdf_rs` types. It converts them into
//! [`Robot`], orders the links parent before child, and refuses what is not physical: non-positive
//! masses, inertias that are not positive definite or break the triangle inequality, inverted,
//! non-finite or implausible limits ([`MAX_EFFORT_NM`], [`MAX_VELOCITY_RAD_S`],
//! [`MAX_POSITION_RAD`]), joint kinds we do not model, and anything that is not a single tree.

use super::error::ModelError;
use super::robot::{ActuatedJoint, CollisionBox, JointKind, JointLimits, Link, LinkJoint, Robot};
use super::spatial::{Placement, SpatialInertia};
use nalgebra::{Isometry3, Matrix3, SymmetricEigen, Translation3, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::Path;

impl Robot {
    /// Read and validate a URDF file.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Robot, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Read {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        parse(&text).map_err(|e| match e {
            ModelError::Malformed { message, .. } => ModelError::Malformed {
                origin: Some(path.to_path_buf()),
                message,
            },
            other => other,
        })
    }

    /// Parse and validate URDF text.
    pub fn from_urdf_str(text: &str) -> Result<Robot, ModelError> {
        parse(text)
    }
}

fn parse(text: &str) -> Result<Robot, ModelError> {
    let urdf = urdf_rs::read_from_string(text).map_err(|e| ModelError::Malformed {
        origin: None,
        message: e.to_string(),
    })?;
    convert(&urdf)
}

fn pose(p: &urdf_rs::Pose) -> Placement {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Placement::from_isometry(&Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    ))
}

fn finite_pose(p: &urdf_rs::Pose) -> bool {
    p.xyz.0.iter().chain(p.rpy.0.iter()).all(|v| v.is_finite())
}

fn is_identity(p: &urdf_rs::Pose) -> bool {
    p.rpy.0.iter().all(|a| *a == 0.0)
}

struct Tree<'a> {
    /// For each link name, the joint whose child it is.
    parent_joint: HashMap<&'a str, &'a urdf_rs::Joint>,
    /// For each link name, the joints whose parent it is, in file order.
    children: HashMap<&'a str, Vec<&'a urdf_rs::Joint>>,
}

fn build_tree(urdf: &urdf_rs::Robot) -> Result<Tree<'_>, ModelError> {
    let names: HashMap<&str, ()> = urdf.links.iter().map(|l| (l.name.as_str(), ())).collect();
    if names.len() != urdf.links.len() {
        return Err(ModelError::Structure("two links share a name".into()));
    }
    let mut parent_joint = HashMap::new();
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    for j in &urdf.joints {
        for end in [&j.parent.link, &j.child.link] {
            if !names.contains_key(end.as_str()) {
                return Err(ModelError::Structure(format!(
                    "joint '{}' names link '{}', which does not exist",
                    j.name, end
                )));
            }
        }
        if parent_joint.insert(j.child.link.as_str(), j).is_some() {
            return Err(ModelError::Structure(format!(
                "link '{}' has more than one parent joint",
                j.child.link
            )));
        }
        children.entry(j.parent.link.as_str()).or_default().push(j);
    }
    Ok(Tree {
        parent_joint,
        children,
    })
}

fn convert(urdf: &urdf_rs::Robot) -> Result<Robot, ModelError> {
    if urdf.links.is_empty() {
        return Err(ModelError::Structure("the URDF has no links".into()));
    }
    let tree = build_tree(urdf)?;
    let roots: Vec<&urdf_rs::Link> = urdf
        .links
        .iter()
        .filter(|l| !tree.parent_joint.contains_key(l.name.as_str()))
        .collect();
    if roots.len() != 1 {
        let names: Vec<&str> = roots.iter().map(|l| l.name.as_str()).collect();
        return Err(ModelError::Structure(format!(
            "expected exactly one root link, found {} ({})",
            roots.len(),
            names.join(", ")
        )));
    }
    let by_name: HashMap<&str, &urdf_rs::Link> =
        urdf.links.iter().map(|l| (l.name.as_str(), l)).collect();
    // Actuated indices follow the joints' order in the file.
    let mut actuated_names = Vec::new();
    for j in &urdf.joints {
        match j.joint_type {
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                actuated_names.push(j.name.as_str())
            }
            urdf_rs::JointType::Fixed => {}
            ref other => {
                return Err(ModelError::Joint {
                    joint: j.name.clone(),
                    message: format!(
                        "type {other:?} is not supported (only revolute, continuous and fixed)"
                    ),
                });
            }
        }
    }
    let index_of: HashMap<&str, usize> = actuated_names
        .iter()
        .enumerate()
        .map(|(i, n)| (*n, i))
        .collect();

    let mut links: Vec<Link> = Vec::with_capacity(urdf.links.len());
    let mut actuated: Vec<Option<ActuatedJoint>> = vec![None; actuated_names.len()];
    // Breadth-first from the root: parents come before children.
    let mut queue: std::collections::VecDeque<(&str, Option<usize>)> =
        std::collections::VecDeque::from([(roots[0].name.as_str(), None)]);
    while let Some((name, parent)) = queue.pop_front() {
        let ul = by_name[name];
        let joint = match tree.parent_joint.get(name) {
            Some(j) => Some(convert_joint(j, &index_of)?),
            None => None,
        };
        let me = links.len();
        if let Some(LinkJoint {
            kind: JointKind::Revolute { index },
            ..
        }) = &joint
        {
            let uj = tree.parent_joint[name];
            actuated[*index] = Some(ActuatedJoint {
                name: uj.name.clone(),
                link: me,
                limits: convert_limits(uj)?,
            });
        }
        links.push(convert_link(ul, parent, joint)?);
        for cj in tree.children.get(name).map(Vec::as_slice).unwrap_or(&[]) {
            queue.push_back((cj.child.link.as_str(), Some(me)));
        }
    }
    if links.len() != urdf.links.len() {
        return Err(ModelError::Structure(
            "the links do not form one connected tree (a cycle or a detached part)".into(),
        ));
    }
    check_massless_frames(&links)?;
    let actuated: Vec<ActuatedJoint> = actuated.into_iter().flatten().collect();
    let total_mass = links.iter().map(|l| l.mass).sum();
    Ok(Robot {
        name: urdf.name.clone(),
        links,
        actuated,
        total_mass,
    })
}

fn convert_joint(
    j: &urdf_rs::Joint,
    index_of: &HashMap<&str, usize>,
) -> Result<LinkJoint, ModelError> {
    let kind = match index_of.get(j.name.as_str()) {
        Some(&index) => JointKind::Revolute { index },
        None => JointKind::Fixed,
    };
    if !finite_pose(&j.origin) {
        return Err(ModelError::Joint {
            joint: j.name.clone(),
            message: "origin has a non-finite value (xyz and rpy must be finite)".into(),
        });
    }
    let axis = Vector3::from(j.axis.xyz.0);
    let norm = axis.norm();
    if matches!(kind, JointKind::Revolute { .. }) && !(norm.is_finite() && norm > 1e-9) {
        return Err(ModelError::Joint {
            joint: j.name.clone(),
            message: "axis must be a non-zero finite vector".into(),
        });
    }
    Ok(LinkJoint {
        name: j.name.clone(),
        kind,
        origin: pose(&j.origin),
        origin_is_translation: is_identity(&j.origin),
        axis: if norm > 1e-9 {
            axis / norm
        } else {
            Vector3::z()
        },
    })
}

/// The largest effort limit accepted, N m. A kid-size humanoid's servos hold a few N m (the
/// checked-in robots say 2.94 N m; the strongest hobby and Dynamixel-class servos of that size
/// stall below 10 N m), so 1000 N m leaves two orders of magnitude of headroom and still refuses
/// placeholders such as `1e300` and unit slips (N mm for N m) that would switch the torque
/// constraint off.
pub const MAX_EFFORT_NM: f64 = 1000.0;

/// The largest velocity limit accepted, rad/s. Such servos turn at 5-10 rad/s without load (the
/// checked-in robots say 5.24 rad/s); 100 rad/s (about 950 rpm) is above any geared servo and
/// refuses placeholders that would switch the per-tick rate guard off.
pub const MAX_VELOCITY_RAD_S: f64 = 100.0;

/// The largest magnitude of a revolute joint's position limit, rad: two turns either way. A joint
/// that turns further is a `continuous` joint, which has no position limits.
pub const MAX_POSITION_RAD: f64 = 4.0 * std::f64::consts::PI;

fn limit_err(j: &urdf_rs::Joint, field: &'static str, value: f64, bound: String) -> ModelError {
    ModelError::Limit {
        joint: j.name.clone(),
        field,
        value,
        bound,
    }
}

/// The `<limit>` of an actuated joint. A revolute joint's `lower` and `upper` must be finite,
/// within [`MAX_POSITION_RAD`] and ordered; a continuous joint's are ignored (it has none, as
/// the URDF specification says) and become infinite. Both kinds need `effort` in
/// (0, [`MAX_EFFORT_NM`]] and `velocity` in (0, [`MAX_VELOCITY_RAD_S`]]: the torque constraint
/// and the servo stream's rate guard depend on them.
fn convert_limits(j: &urdf_rs::Joint) -> Result<JointLimits, ModelError> {
    let l = &j.limit;
    let (lower, upper) = if j.joint_type == urdf_rs::JointType::Continuous {
        (-f64::INFINITY, f64::INFINITY)
    } else {
        for (field, v) in [("lower", l.lower), ("upper", l.upper)] {
            if !(v.is_finite() && v.abs() <= MAX_POSITION_RAD) {
                return Err(limit_err(
                    j,
                    field,
                    v,
                    format!(
                        "must be finite and within +-{MAX_POSITION_RAD:.4} rad (two turns; a \
                         joint that turns further is continuous)"
                    ),
                ));
            }
        }
        if l.lower >= l.upper {
            return Err(limit_err(
                j,
                "lower",
                l.lower,
                format!(
                    "must be below upper = {} rad (inverted limits)",
                    fmt_value(l.upper)
                ),
            ));
        }
        (l.lower, l.upper)
    };
    for (field, v, max, unit) in [
        ("velocity", l.velocity, MAX_VELOCITY_RAD_S, "rad/s"),
        ("effort", l.effort, MAX_EFFORT_NM, "N m"),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= max) {
            return Err(limit_err(
                j,
                field,
                v,
                format!("must be finite and in (0, {max}] {unit}"),
            ));
        }
    }
    Ok(JointLimits {
        lower,
        upper,
        velocity: l.velocity,
        effort: l.effort,
    })
}

/// A limit as an error shows it: plain for ordinary magnitudes, in exponent form for huge or
/// tiny ones (`1e300`, not three hundred digits).
pub(super) fn fmt_value(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn inertia_err(link: &str, message: String) -> ModelError {
    ModelError::Inertia {
        link: link.to_string(),
        message,
    }
}

fn convert_link(
    ul: &urdf_rs::Link,
    parent: Option<usize>,
    joint: Option<LinkJoint>,
) -> Result<Link, ModelError> {
    let inertial = &ul.inertial;
    let mass = inertial.mass.value;
    let i = &inertial.inertia;
    let tensor = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    if !mass.is_finite() || mass < 0.0 {
        return Err(inertia_err(
            &ul.name,
            format!("mass {mass} kg must be finite and > 0"),
        ));
    }
    if !finite_pose(&inertial.origin) {
        return Err(inertia_err(
            &ul.name,
            "inertial origin has a non-finite value (xyz and rpy must be finite)".into(),
        ));
    }
    let origin = pose(&inertial.origin);
    // The tensor is given in the inertial frame; express it in the link frame.
    let inertia_com = origin.rot * tensor * origin.rot.transpose();
    if mass > 0.0 {
        check_inertia(&ul.name, &tensor)?;
    } else if tensor.iter().any(|v| *v != 0.0) {
        return Err(inertia_err(
            &ul.name,
            "mass is 0 kg but the inertia is not zero".into(),
        ));
    }
    let com = origin.pos;
    let mut boxes = Vec::new();
    for c in &ul.collision {
        if let urdf_rs::Geometry::Box { size } = &c.geometry {
            let size = Vector3::from(size.0);
            if !finite_pose(&c.origin) || !size.iter().all(|v| v.is_finite() && *v > 0.0) {
                return Err(inertia_err(
                    &ul.name,
                    format!(
                        "collision box must have a finite origin and a finite size > 0 m (size {} {} {})",
                        size.x, size.y, size.z
                    ),
                ));
            }
            boxes.push(CollisionBox {
                origin: pose(&c.origin),
                size,
            });
        }
    }
    Ok(Link {
        name: ul.name.clone(),
        parent,
        joint,
        mass,
        com,
        inertia_com,
        spatial: SpatialInertia::new(mass, &com, &inertia_com),
        boxes,
    })
}

/// Positive definite and the triangle inequality on the principal moments.
fn check_inertia(link: &str, tensor: &Matrix3<f64>) -> Result<(), ModelError> {
    if tensor.iter().any(|v| !v.is_finite()) {
        return Err(inertia_err(link, "inertia has a non-finite entry".into()));
    }
    let eig = SymmetricEigen::new(*tensor).eigenvalues;
    let scale = eig.amax().max(1e-300);
    if eig.iter().any(|e| *e <= 1e-12 * scale) {
        return Err(inertia_err(
            link,
            format!(
                "inertia is not positive definite (principal moments {:.3e}, {:.3e}, {:.3e} kg m^2)",
                eig[0], eig[1], eig[2]
            ),
        ));
    }
    for k in 0..3 {
        let (a, b, c) = (eig[k], eig[(k + 1) % 3], eig[(k + 2) % 3]);
        if a + b < c * (1.0 - 1e-9) {
            return Err(inertia_err(
                link,
                format!(
                    "inertia breaks the triangle inequality: principal moments {a:.3e} + {b:.3e} < {c:.3e} kg m^2"
                ),
            ));
        }
    }
    Ok(())
}

/// A link of zero mass is a frame: it must hang on a fixed joint and carry only other frames.
fn check_massless_frames(links: &[Link]) -> Result<(), ModelError> {
    if links[0].mass <= 0.0 {
        return Err(inertia_err(
            &links[0].name,
            "the root link is the floating base and needs mass > 0 kg".into(),
        ));
    }
    for (idx, l) in links.iter().enumerate() {
        if l.mass > 0.0 {
            continue;
        }
        let on_fixed = matches!(
            l.joint.as_ref().map(|j| j.kind),
            Some(JointKind::Fixed) | None
        );
        let carries_mass = subtree_has_mass(links, idx);
        if !on_fixed || carries_mass {
            return Err(inertia_err(
                &l.name,
                "mass must be > 0 kg (massless links are allowed only as frames on fixed joints)"
                    .into(),
            ));
        }
    }
    Ok(())
}

fn subtree_has_mass(links: &[Link], root: usize) -> bool {
    links.iter().enumerate().any(|(i, l)| {
        i != root && l.mass > 0.0 && {
            let mut p = l.parent;
            let mut found = false;
            while let Some(pp) = p {
                if pp == root {
                    found = true;
                    break;
                }
                p = links[pp].parent;
            }
            found
        }
    })
}

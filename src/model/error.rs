//! Errors of the robot model: each names the file, link or joint and the rule it breaks.

use std::path::PathBuf;

/// Why a robot description was refused.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The URDF file could not be read.
    #[error("cannot read URDF {path}: {message}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        message: String,
    },
    /// The URDF text is not a well-formed robot description.
    #[error("malformed URDF{}: {message}", origin_suffix(.origin))]
    Malformed {
        /// The file, when read from one.
        origin: Option<PathBuf>,
        /// What the parser said.
        message: String,
    },
    /// The kinematic structure is not a tree with one root.
    #[error("URDF structure: {0}")]
    Structure(String),
    /// A link's mass or inertia is not physical.
    #[error("link '{link}': {message}")]
    Inertia {
        /// The link.
        link: String,
        /// The rule it breaks.
        message: String,
    },
    /// A joint is of a kind we do not model, or its limits or axis are invalid.
    #[error("joint '{joint}': {message}")]
    Joint {
        /// The joint.
        joint: String,
        /// The rule it breaks.
        message: String,
    },
    /// A joint's `<limit>` value is out of its bounds.
    #[error("joint '{joint}': limit {field} = {}: {bound}", shown(.value))]
    Limit {
        /// The joint.
        joint: String,
        /// The attribute of `<limit>`: `lower`, `upper`, `velocity` or `effort`.
        field: &'static str,
        /// Its value in the URDF.
        value: f64,
        /// The bound it breaks, with its unit.
        bound: String,
    },
    /// The gait needs a joint or link the URDF lacks.
    #[error("URDF lacks the {what} '{name}' that the gait needs")]
    Missing {
        /// "joint" or "link".
        what: &'static str,
        /// Its name.
        name: String,
    },
    /// A foot has no box collision geometry to make a sole of, and the roles give no sole
    /// rectangle.
    #[error(
        "foot link '{link}' has no box collision geometry to define its sole '{sole}': \
         give robot.sole_rectangle (length_m, width_m, center_m)"
    )]
    NoSole {
        /// The foot link.
        link: String,
        /// The sole frame's link.
        sole: String,
    },
    /// One of the robot's roles (the params file's `robot` section) does not fit the URDF.
    #[error("robot.{role}: {problem}")]
    Role {
        /// The role, as the params file spells it (`left_leg[3]`, `mirror[2][1]`).
        role: String,
        /// What is wrong.
        problem: String,
    },
    /// A joint vector has the wrong length.
    #[error("{what} has {got} values but the robot has {expected} actuated joints")]
    Dimension {
        /// Which vector.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The number of actuated joints.
        expected: usize,
    },
}

fn shown(value: &f64) -> String {
    super::urdf::fmt_value(*value)
}

fn origin_suffix(origin: &Option<PathBuf>) -> String {
    origin
        .as_ref()
        .map(|p| format!(" {}", p.display()))
        .unwrap_or_default()
}

//! The gait file (`gait.yaml`): timing, step parameters, key poses by joint name, the cost
//! breakdown, the optimiser settings with the seed, and the convergence history. The node and
//! `re-gait export` start from it.

use crate::gait::evaluate::{CostSettings, Evaluation};
use crate::gait::{GaitContext, GaitSpec, KeyPoses};
use crate::optim::IterationReport;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The format tag written into every gait file.
pub const FORMAT: &str = "re-gait/gait/v1";

/// One key pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyPoseEntry {
    /// `toe_off`, `apex` or `heel_strike`.
    pub name: String,
    /// Time within the step, s.
    pub time_s: f64,
    /// Joint positions by URDF joint name, rad.
    pub joints: BTreeMap<String, f64>,
}

/// What produced the gait.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizerRecord {
    /// `eda`, `pbilc`, or `none` for an unoptimised gait.
    pub algorithm: String,
    /// P.
    pub population: u32,
    /// Q.
    pub selected: u32,
    /// alpha.
    pub learning_rate: f64,
    /// Iterations run.
    pub iterations: u32,
    /// Cost evaluations used.
    pub evaluations: u32,
    /// The RNG seed.
    pub seed: u64,
    /// Wall time, s.
    pub elapsed_s: f64,
    /// Samples per step used by the cost.
    pub samples_per_step: u32,
    /// beta_f.
    pub zmp_weight: f64,
}

/// The whole file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// The URDF robot name.
    pub robot: String,
    /// Step timing and geometry.
    pub spec: GaitSpec,
    /// The stand's pelvis drop, m.
    pub pelvis_drop_m: f64,
    /// The cost settings the gait was scored and checked with, the servo model among them (its
    /// commands depend on it), so `export` reproduces the gait's outputs anywhere. Gait files
    /// written before they were recorded have none: `export` then takes the params'.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost: Option<CostSettings>,
    /// Actuated joints in URDF order.
    pub joint_names: Vec<String>,
    /// The three key poses of the left-stance step.
    pub key_poses: Vec<KeyPoseEntry>,
    /// The cost breakdown.
    pub evaluation: Evaluation,
    /// The optimiser.
    pub optimizer: OptimizerRecord,
    /// What the search started from, when not the initial guess (a warm start: the cached
    /// gait's file name).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub started_from: Option<String>,
    /// The node's checks this gait passed before it was kept in the gait cache (none for a gait
    /// written offline).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checked: Option<WalkChecked>,
    /// Convergence history.
    pub history: Vec<IterationReport>,
}

/// What the node checked of a gait before it kept it: its whole walk at 1 kHz with every stop
/// ([`crate::gait::walker::check_walk_stops`]) and its commands streamed at `servo_rate_hz`
/// ([`crate::gait::walker::command_rate_violation`]), all passed, by the build whose code
/// fingerprint is `code` ([`crate::app::gait_cache::CODE`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WalkChecked {
    /// The code fingerprint of the build that checked it.
    pub code: String,
    /// The servo rate its commands were checked at, Hz.
    pub servo_rate_hz: f64,
}

/// Why a gait file was refused.
#[derive(Debug, thiserror::Error)]
pub enum GaitFileError {
    /// Not YAML of this shape.
    #[error("gait file: {0}")]
    Parse(String),
    /// Made for another robot, or joints missing.
    #[error("gait file: {0}")]
    Mismatch(String),
}

impl GaitFile {
    /// Key poses as full joint vectors for `ctx`'s robot.
    pub fn key_poses(&self, ctx: &GaitContext) -> Result<KeyPoses, GaitFileError> {
        if self.format != FORMAT {
            return Err(GaitFileError::Mismatch(format!(
                "format '{}' is not '{FORMAT}'",
                self.format
            )));
        }
        if self.key_poses.len() != 3 {
            return Err(GaitFileError::Mismatch(format!(
                "expected 3 key poses, found {}",
                self.key_poses.len()
            )));
        }
        let names = ctx.robot.joint_names();
        let mut poses: [Vec<f64>; 3] = Default::default();
        for (k, entry) in self.key_poses.iter().enumerate() {
            let mut q = Vec::with_capacity(names.len());
            for n in &names {
                let v = entry.joints.get(n).copied().ok_or_else(|| {
                    GaitFileError::Mismatch(format!("key pose '{}' lacks joint '{n}'", entry.name))
                })?;
                if !v.is_finite() {
                    return Err(GaitFileError::Mismatch(format!(
                        "key pose '{}' joint '{n}' is not finite",
                        entry.name
                    )));
                }
                q.push(v);
            }
            poses[k] = q;
        }
        Ok(KeyPoses { poses })
    }

    /// Key pose entries from vectors.
    pub fn entries(ctx: &GaitContext, spec: &GaitSpec, key: &KeyPoses) -> Vec<KeyPoseEntry> {
        let names = ctx.robot.joint_names();
        let times = spec.key_times();
        ["toe_off", "apex", "heel_strike"]
            .iter()
            .enumerate()
            .map(|(k, n)| KeyPoseEntry {
                name: (*n).to_string(),
                time_s: times[k],
                joints: names
                    .iter()
                    .cloned()
                    .zip(key.poses[k].iter().copied())
                    .collect(),
            })
            .collect()
    }

    /// Parse YAML text.
    pub fn from_yaml(text: &str) -> Result<GaitFile, GaitFileError> {
        serde_yaml::from_str(text).map_err(|e| GaitFileError::Parse(e.to_string()))
    }

    /// As YAML text.
    pub fn to_yaml(&self) -> Result<String, GaitFileError> {
        serde_yaml::to_string(self).map_err(|e| GaitFileError::Parse(e.to_string()))
    }
}

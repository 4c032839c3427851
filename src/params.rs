//! The parameter schema: every gait, cost and optimiser setting with its unit, default and bounds,
//! read from a ROS 2 params file (`re_gait: ros__parameters: {...}`) with unknown keys rejected,
//! and validated once. Errors name the field and the bound.

use crate::gait::GaitSpec;
use crate::gait::evaluate::{Balance, CostSettings};
use crate::gait::servo::ServoModel;
use crate::optim::{GaussianEdaSettings, PbilcSettings};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A parameter outside its bounds, or a file that cannot be read.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ParamError {
    /// A value outside its bounds.
    #[error("{field} = {value} is out of bounds: {bound}")]
    Bound {
        /// Dotted field name.
        field: String,
        /// The value given.
        value: String,
        /// The rule.
        bound: String,
    },
    /// The file could not be read or parsed.
    #[error("params file {path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What went wrong (serde names unknown keys and the expected ones).
        message: String,
    },
}

fn check(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<(), ParamError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ParamError::Bound {
            field: field.to_string(),
            value: format!("{value}"),
            bound: format!("must be a finite number in [{lo}, {hi}] {unit}"),
        })
    }
}

fn check_open(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<(), ParamError> {
    if value.is_finite() && value > lo && value <= hi {
        Ok(())
    } else {
        Err(ParamError::Bound {
            field: field.to_string(),
            value: format!("{value}"),
            bound: format!("must be a finite number in ({lo}, {hi}] {unit}"),
        })
    }
}

fn check_int(field: &str, value: u64, lo: u64, hi: u64) -> Result<(), ParamError> {
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(ParamError::Bound {
            field: field.to_string(),
            value: format!("{value}"),
            bound: format!("must be an integer in [{lo}, {hi}]"),
        })
    }
}

/// The standing pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StandParams {
    /// How far the pelvis is lowered from the straight-legged pose, m (bent knees).
    pub pelvis_drop_m: f64,
}

impl Default for StandParams {
    fn default() -> Self {
        Self {
            pelvis_drop_m: 0.03,
        }
    }
}

/// Step timing and geometry (see [`GaitSpec`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitParams {
    /// Forward displacement of one step, m, in [0, 0.12].
    pub step_length_m: f64,
    /// Swing-sole clearance at the apex, m, in [0.005, 0.08] (and below the leg length).
    pub step_height_m: f64,
    /// One step, s, in [0.2, 5].
    pub step_period_s: f64,
    /// Fraction of a step in double support, in [0.05, 0.6].
    pub double_support_ratio: f64,
    /// Apex time as a fraction of single support, in [0.2, 0.8].
    pub apex_ratio: f64,
    /// Fraction of single support at each end where the swing leg blends into its footprint
    /// lock, in [0.05, 0.45].
    pub blend_ratio: f64,
    /// Counter-phase arm swing at the shoulder pitch joints, rad, in [0, 0.6].
    pub arm_swing_rad: f64,
    /// Height above its footprint at which the swing sole arrives, set down early in double
    /// support, m, in [0, 0.01] (see [`GaitSpec::landing_clearance_m`]).
    pub landing_clearance_m: f64,
}

impl Default for GaitParams {
    fn default() -> Self {
        Self {
            step_length_m: 0.04,
            step_height_m: 0.03,
            step_period_s: 0.6,
            double_support_ratio: 0.2,
            apex_ratio: 0.5,
            blend_ratio: 0.25,
            arm_swing_rad: 0.0,
            landing_clearance_m: 0.001,
        }
    }
}

impl GaitParams {
    /// Check every bound.
    pub fn validate(&self) -> Result<(), ParamError> {
        check("gait.step_length_m", self.step_length_m, 0.0, 0.12, "m")?;
        check("gait.step_height_m", self.step_height_m, 0.005, 0.08, "m")?;
        check("gait.step_period_s", self.step_period_s, 0.2, 5.0, "s")?;
        check(
            "gait.double_support_ratio",
            self.double_support_ratio,
            0.05,
            0.6,
            "",
        )?;
        check("gait.apex_ratio", self.apex_ratio, 0.2, 0.8, "")?;
        check("gait.blend_ratio", self.blend_ratio, 0.05, 0.45, "")?;
        check("gait.arm_swing_rad", self.arm_swing_rad, 0.0, 0.6, "rad")?;
        check(
            "gait.landing_clearance_m",
            self.landing_clearance_m,
            0.0,
            0.01,
            "m",
        )
    }

    /// As a gait specification.
    pub fn spec(&self) -> GaitSpec {
        GaitSpec {
            step_length_m: self.step_length_m,
            step_height_m: self.step_height_m,
            step_period_s: self.step_period_s,
            double_support_ratio: self.double_support_ratio,
            apex_ratio: self.apex_ratio,
            blend_ratio: self.blend_ratio,
            arm_swing_rad: self.arm_swing_rad,
            landing_clearance_m: self.landing_clearance_m,
        }
    }
}

/// The cost of eq. (12) and the balance constraint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CostParams {
    /// beta_f in [0, 1]; beta_g = 1 - beta_f.
    pub zmp_weight: f64,
    /// ZMP deviation that costs 1/2, m, in (0, 1].
    pub zmp_scale_m: f64,
    /// Torque that costs 1, N m, in (0, 100].
    pub torque_scale_nm: f64,
    /// Samples per step, in [5, 10000] (the paper's s_n = 10 per gait is 5 per step).
    pub samples_per_step: u32,
    /// Required ZMP margin inside the support polygon, m, in [0, 0.05].
    pub min_zmp_margin_m: f64,
    /// `full` (x and y) or `sagittal` (x only, the paper's planar model).
    pub balance: Balance,
    /// The servos' proportional band: angle error at stall torque, rad, in [0, 0.35]; 0 turns the
    /// servo model off (see [`crate::gait::servo`]).
    pub servo_stall_error_rad: f64,
    /// Rotor inertia reflected to each joint, kg m^2, in [0, 1].
    pub rotor_inertia_kg_m2: f64,
    /// Largest pelvis tilt from upright, rad, in [0.01, 3.1416] (the torso sits on the pelvis).
    pub max_pelvis_tilt_rad: f64,
}

impl Default for CostParams {
    fn default() -> Self {
        Self {
            zmp_weight: 0.5,
            zmp_scale_m: 0.01,
            torque_scale_nm: 1.0,
            samples_per_step: 100,
            min_zmp_margin_m: 0.005,
            balance: Balance::Full,
            servo_stall_error_rad: ServoModel::default().stall_error_rad,
            rotor_inertia_kg_m2: ServoModel::default().rotor_inertia_kg_m2,
            max_pelvis_tilt_rad: 10f64.to_radians(),
        }
    }
}

impl CostParams {
    /// Check every bound.
    pub fn validate(&self) -> Result<(), ParamError> {
        check("cost.zmp_weight", self.zmp_weight, 0.0, 1.0, "")?;
        check_open("cost.zmp_scale_m", self.zmp_scale_m, 0.0, 1.0, "m")?;
        check(
            "cost.servo_stall_error_rad",
            self.servo_stall_error_rad,
            0.0,
            0.35,
            "rad",
        )?;
        check(
            "cost.max_pelvis_tilt_rad",
            self.max_pelvis_tilt_rad,
            0.01,
            std::f64::consts::PI,
            "rad",
        )?;
        check(
            "cost.rotor_inertia_kg_m2",
            self.rotor_inertia_kg_m2,
            0.0,
            1.0,
            "kg m^2",
        )?;
        check_open(
            "cost.torque_scale_nm",
            self.torque_scale_nm,
            0.0,
            100.0,
            "N m",
        )?;
        check_int(
            "cost.samples_per_step",
            self.samples_per_step.into(),
            5,
            10_000,
        )?;
        check(
            "cost.min_zmp_margin_m",
            self.min_zmp_margin_m,
            0.0,
            0.05,
            "m",
        )
    }

    /// As cost settings.
    pub fn settings(&self) -> CostSettings {
        CostSettings {
            zmp_weight: self.zmp_weight,
            zmp_scale_m: self.zmp_scale_m,
            torque_scale_nm: self.torque_scale_nm,
            samples_per_step: self.samples_per_step as usize,
            min_zmp_margin_m: self.min_zmp_margin_m,
            balance: self.balance,
            max_pelvis_tilt_rad: self.max_pelvis_tilt_rad,
            constraint_margin: 0.0,
            servo: ServoModel {
                stall_error_rad: self.servo_stall_error_rad,
                rotor_inertia_kg_m2: self.rotor_inertia_kg_m2,
            },
        }
    }
}

/// Which optimiser runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Algorithm {
    /// The default: the full-covariance Gaussian EDA with CMA-ES's estimation step
    /// ([`crate::optim::GaussianEda`]).
    #[default]
    Eda,
    /// The paper's univariate PBILc ([`crate::optim::Pbilc`]); the `paper` preset.
    Pbilc,
}

impl Algorithm {
    /// The name in params files, gait files and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Algorithm::Eda => "eda",
            Algorithm::Pbilc => "pbilc",
        }
    }
}

impl std::fmt::Display for Algorithm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Algorithm {
    type Err = ParamError;

    fn from_str(s: &str) -> Result<Algorithm, ParamError> {
        match s {
            "eda" => Ok(Algorithm::Eda),
            "pbilc" => Ok(Algorithm::Pbilc),
            other => Err(ParamError::Bound {
                field: "optimizer.algorithm".into(),
                value: other.into(),
                bound: "must be eda or pbilc".into(),
            }),
        }
    }
}

/// The optimiser.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimizerParams {
    /// `eda` (the default) or `pbilc` (the paper's).
    pub algorithm: Algorithm,
    /// Population size P, in [3, 10000]; even and at least 4 for the eda (mirrored pairs).
    pub population: u32,
    /// Selected Q, 2 <= Q < P. PBILc: the Q best set the spread. Eda: mu, the number of best
    /// mirrored pairs whose better half has a positive weight, also Q < P/2.
    pub selected: u32,
    /// PBILc's learning rate alpha in (0, 1]. Validated always, unused by the eda (its rates
    /// follow from P, Q and the dimension).
    pub learning_rate: f64,
    /// Iterations, in [1, 100000].
    pub iterations: u32,
    /// RNG seed (0: a fresh one, reported).
    pub seed: u64,
    /// Each variable is searched within this distance of its start, rad, in (0, 1.5].
    pub search_radius_rad: f64,
    /// Initial spread of every variable, rad, in (0, 1].
    pub initial_sigma_rad: f64,
    /// Evaluation threads, in [1, 64].
    pub threads: u32,
}

impl Default for OptimizerParams {
    fn default() -> Self {
        Self {
            algorithm: Algorithm::Eda,
            population: 20,
            selected: 5,
            learning_rate: 0.1,
            iterations: 200,
            seed: 1,
            search_radius_rad: 0.3,
            initial_sigma_rad: 0.02,
            threads: 2,
        }
    }
}

impl OptimizerParams {
    /// Check every bound.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_int("optimizer.population", self.population.into(), 3, 10_000)?;
        if self.selected < 2 || self.selected >= self.population {
            return Err(ParamError::Bound {
                field: "optimizer.selected".into(),
                value: self.selected.to_string(),
                bound: format!(
                    "must satisfy 2 <= Q < P = {} (Q selected, P population)",
                    self.population
                ),
            });
        }
        check_open("optimizer.learning_rate", self.learning_rate, 0.0, 1.0, "")?;
        if self.algorithm == Algorithm::Eda {
            self.validate_eda()?;
        }
        check_int("optimizer.iterations", self.iterations.into(), 1, 100_000)?;
        check_open(
            "optimizer.search_radius_rad",
            self.search_radius_rad,
            0.0,
            1.5,
            "rad",
        )?;
        check_open(
            "optimizer.initial_sigma_rad",
            self.initial_sigma_rad,
            0.0,
            1.0,
            "rad",
        )?;
        check_int("optimizer.threads", self.threads.into(), 1, 64)
    }

    /// The eda's extra rules: mirrored pairs need an even P, and Q counts pairs.
    fn validate_eda(&self) -> Result<(), ParamError> {
        if !self.population.is_multiple_of(2) {
            return Err(ParamError::Bound {
                field: "optimizer.population".into(),
                value: self.population.to_string(),
                bound: "must be even for the eda (it samples mirrored pairs)".into(),
            });
        }
        if self.selected >= self.population / 2 {
            return Err(ParamError::Bound {
                field: "optimizer.selected".into(),
                value: self.selected.to_string(),
                bound: format!(
                    "must satisfy 2 <= Q < P/2 = {} for the eda (Q of the P/2 mirrored pairs)",
                    self.population / 2
                ),
            });
        }
        Ok(())
    }

    /// PBILc's settings.
    pub fn pbilc(&self) -> PbilcSettings {
        PbilcSettings {
            population: self.population as usize,
            selected: self.selected as usize,
            learning_rate: self.learning_rate,
        }
    }

    /// The eda's settings (mirrored, active, no restarts).
    pub fn eda(&self) -> GaussianEdaSettings {
        GaussianEdaSettings {
            selected: self.selected as usize,
            ..GaussianEdaSettings::new(self.population as usize)
        }
    }
}

/// Everything under `re_gait: ros__parameters:`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// The URDF file; empty: the embedded Robo-Erectus.
    pub urdf: String,
    /// The standing pose.
    pub stand: StandParams,
    /// Step timing and geometry.
    pub gait: GaitParams,
    /// The cost.
    pub cost: CostParams,
    /// The optimiser.
    pub optimizer: OptimizerParams,
    /// The node's own settings (servo rate, look-ahead, service mapping): read by the node.
    pub node: Option<serde_yaml::Value>,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct Inner {
    #[serde(rename = "ros__parameters")]
    ros_parameters: Params,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct File {
    re_gait: Inner,
}

impl Params {
    /// Check every bound.
    pub fn validate(&self) -> Result<(), ParamError> {
        check(
            "stand.pelvis_drop_m",
            self.stand.pelvis_drop_m,
            0.0,
            0.15,
            "m",
        )?;
        self.gait.validate()?;
        self.cost.validate()?;
        self.optimizer.validate()
    }

    /// Parse params-file text and validate it.
    pub fn from_yaml(text: &str, origin: &str) -> Result<Params, ParamError> {
        let f: File = serde_yaml::from_str(text).map_err(|e| ParamError::File {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        f.re_gait.ros_parameters.validate()?;
        Ok(f.re_gait.ros_parameters)
    }

    /// Read and validate a params file.
    pub fn from_file(path: &Path) -> Result<Params, ParamError> {
        let text = std::fs::read_to_string(path).map_err(|e| ParamError::File {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Params::from_yaml(&text, &path.display().to_string())
    }

    /// As params-file text.
    pub fn to_yaml(&self) -> String {
        let f = File {
            re_gait: Inner {
                ros_parameters: self.clone(),
            },
        };
        serde_yaml::to_string(&f).unwrap_or_default()
    }

    /// The paper's reproduction setting: the 7-link model, PBILc with P = 40, Q = 20,
    /// alpha = 0.01, 200 iterations, s_n = 10 samples per gait (5 per step), sagittal balance,
    /// and the paper's idealisations: no servo model, no posture bound, no landing clearance.
    pub fn paper() -> Params {
        let mut p = Params {
            urdf: "urdf/re_sagittal7.urdf".into(),
            ..Default::default()
        };
        p.optimizer.algorithm = Algorithm::Pbilc;
        p.optimizer.population = 40;
        p.optimizer.selected = 20;
        p.optimizer.learning_rate = 0.01;
        p.optimizer.iterations = 200;
        p.cost.samples_per_step = 5;
        p.cost.balance = Balance::Sagittal;
        p.gait.step_period_s = 0.8;
        p.gait.step_length_m = 0.03;
        p.gait.step_height_m = 0.02;
        // The paper's model: ideal actuators, no posture bound, feet planned to meet the floor.
        p.cost.servo_stall_error_rad = 0.0;
        p.cost.rotor_inertia_kg_m2 = 0.0;
        p.cost.max_pelvis_tilt_rad = std::f64::consts::PI;
        p.gait.landing_clearance_m = 0.0;
        p
    }
}

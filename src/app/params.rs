//! The parameter schema, one for the whole program: every stand, gait, cost, optimiser and node
//! setting with its unit, default and bounds, read once from a ROS 2 params file
//! (`re_gait: ros__parameters: {...}`; the node name may also be written `/re_gait` or `/**`, as
//! launch files do), with unknown keys rejected, and validated once by [`Params::validate`]. The
//! `gait` section is the gait layer's [`GaitSpec`], the `cost` section its [`CostSettings`] and the
//! `robot` section the model's [`RobotRoles`] themselves, so a setting is declared in one place.
//! Errors name the field and the bound.

use crate::gait::GaitSpec;
use crate::gait::evaluate::{Balance, CostSettings};
use crate::model::{Robot, RobotRoles};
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
    /// An environment variable the node reads is malformed.
    #[error("{name}={value:?} is not valid: {expected}")]
    Env {
        /// The variable.
        name: &'static str,
        /// Its value.
        value: String,
        /// What it should be.
        expected: &'static str,
    },
    /// A parameter name the params tree does not have.
    #[error("the params have no `{name}`")]
    Unknown {
        /// The dotted name given.
        name: String,
    },
    /// A value of the wrong type for its field.
    #[error("{field} = {value}: {message}")]
    Type {
        /// Dotted field name.
        field: String,
        /// The value given.
        value: String,
        /// What was wrong (the type it must have).
        message: String,
    },
    /// The file could not be read.
    #[error("cannot read params file {path}: {message}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        message: String,
    },
    /// The file could not be parsed.
    #[error("params file {path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What went wrong (serde names unknown keys and the expected ones).
        message: String,
    },
}

fn check(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<(), ParamError> {
    Bound::closed(field, lo, hi, unit).check(value)
}

fn check_open(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<(), ParamError> {
    Bound::open(field, lo, hi, unit).check(value)
}

/// The simple bound of one numeric field, `[lo, hi]` or `(lo, hi]`: what the validation checks
/// and what the node's parameter descriptions report, declared once in the rule tables below.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound<'a> {
    /// Dotted field name.
    pub field: &'a str,
    /// The lower end.
    pub lo: f64,
    /// The upper end (included).
    pub hi: f64,
    /// `lo` itself is out of bounds: `(lo, hi]`.
    pub open_low: bool,
    /// An integer field.
    pub integer: bool,
    /// The unit, or empty.
    pub unit: &'a str,
}

impl<'a> Bound<'a> {
    const fn closed(field: &'a str, lo: f64, hi: f64, unit: &'a str) -> Bound<'a> {
        Bound {
            field,
            lo,
            hi,
            open_low: false,
            integer: false,
            unit,
        }
    }

    const fn open(field: &'a str, lo: f64, hi: f64, unit: &'a str) -> Bound<'a> {
        Bound {
            open_low: true,
            ..Bound::closed(field, lo, hi, unit)
        }
    }

    const fn int(field: &'a str, lo: u64, hi: u64) -> Bound<'a> {
        Bound {
            integer: true,
            ..Bound::closed(field, lo as f64, hi as f64, "")
        }
    }

    /// The range as the errors write it: `[lo, hi] unit`, `(lo, hi] unit`.
    pub fn range(&self) -> String {
        let open = if self.open_low { '(' } else { '[' };
        let text = format!("{open}{}, {}]", self.lo, self.hi);
        if self.unit.is_empty() {
            text
        } else {
            format!("{text} {}", self.unit)
        }
    }

    /// Check a real value.
    fn check(&self, value: f64) -> Result<(), ParamError> {
        let low_ok = if self.open_low {
            value > self.lo
        } else {
            value >= self.lo
        };
        if value.is_finite() && low_ok && value <= self.hi {
            return Ok(());
        }
        Err(ParamError::Bound {
            field: self.field.to_string(),
            value: format!("{value}"),
            bound: format!("must be a finite number in {}", self.range()),
        })
    }

    /// Check an integer value.
    fn check_int(&self, value: u64) -> Result<(), ParamError> {
        if (self.lo..=self.hi).contains(&(value as f64)) {
            return Ok(());
        }
        Err(ParamError::Bound {
            field: self.field.to_string(),
            value: format!("{value}"),
            bound: format!("must be an integer in {}", self.range()),
        })
    }
}

/// One field's value checked against its [`Bound`].
#[derive(Clone, Copy, Debug)]
enum Rule {
    Real(Bound<'static>, f64),
    Int(Bound<'static>, u64),
}

impl Rule {
    fn check(&self) -> Result<(), ParamError> {
        match self {
            Rule::Real(b, v) => b.check(*v),
            Rule::Int(b, v) => b.check_int(*v),
        }
    }

    fn bound(&self) -> Bound<'static> {
        match self {
            Rule::Real(b, _) | Rule::Int(b, _) => *b,
        }
    }
}

fn check_all(rules: &[Rule]) -> Result<(), ParamError> {
    rules.iter().try_for_each(Rule::check)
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

/// The bounds of the `gait` section.
fn gait_rules(g: &GaitSpec) -> Vec<Rule> {
    use Rule::Real;
    vec![
        Real(
            Bound::closed("gait.step_length_m", 0.0, 0.12, "m"),
            g.step_length_m,
        ),
        Real(
            Bound::closed("gait.step_height_m", 0.005, 0.08, "m"),
            g.step_height_m,
        ),
        Real(
            Bound::closed("gait.step_period_s", 0.2, 5.0, "s"),
            g.step_period_s,
        ),
        Real(
            Bound::closed("gait.double_support_ratio", 0.05, 0.6, ""),
            g.double_support_ratio,
        ),
        Real(Bound::closed("gait.apex_ratio", 0.2, 0.8, ""), g.apex_ratio),
        Real(
            Bound::closed("gait.blend_ratio", 0.05, 0.45, ""),
            g.blend_ratio,
        ),
        Real(
            Bound::closed("gait.arm_swing_rad", 0.0, 0.6, "rad"),
            g.arm_swing_rad,
        ),
        Real(
            Bound::closed("gait.landing_clearance_m", 0.0, 0.01, "m"),
            g.landing_clearance_m,
        ),
    ]
}

/// The bounds of the `cost` section (in the order the fields were checked before: the first
/// broken one is named).
fn cost_rules(c: &CostSettings) -> Vec<Rule> {
    use Rule::{Int, Real};
    let pi = std::f64::consts::PI;
    vec![
        Real(Bound::closed("cost.zmp_weight", 0.0, 1.0, ""), c.zmp_weight),
        Real(
            Bound::open("cost.zmp_scale_m", 0.0, 1.0, "m"),
            c.zmp_scale_m,
        ),
        Real(
            Bound::closed("cost.servo_stall_error_rad", 0.0, 0.35, "rad"),
            c.servo_stall_error_rad,
        ),
        Real(
            Bound::closed("cost.max_pelvis_tilt_rad", 0.01, pi, "rad"),
            c.max_pelvis_tilt_rad,
        ),
        Real(
            Bound::closed("cost.max_effort_fraction", 0.3, 1.0, ""),
            c.max_effort_fraction,
        ),
        Real(
            Bound::closed("cost.rotor_inertia_kg_m2", 0.0, 1.0, "kg m^2"),
            c.rotor_inertia_kg_m2,
        ),
        Real(
            Bound::open("cost.torque_scale_nm", 0.0, 100.0, "N m"),
            c.torque_scale_nm,
        ),
        Int(
            Bound::int("cost.samples_per_step", 5, 10_000),
            c.samples_per_step.into(),
        ),
        Real(
            Bound::closed("cost.min_zmp_margin_m", 0.0, 0.05, "m"),
            c.min_zmp_margin_m,
        ),
    ]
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
    /// The most cost evaluations one run may take (1 + population x iterations), in
    /// [1, 100000000]: a larger request is refused, so no request occupies the optimiser for
    /// hours. Default 100000 (the default run takes 4,001).
    pub max_evaluations: u64,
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
            max_evaluations: 100_000,
        }
    }
}

impl OptimizerParams {
    /// Check every bound.
    pub fn validate(&self) -> Result<(), ParamError> {
        // The simple bounds, checked in their old order among the cross-field rules.
        let rules = self.rules();
        rules[0].check()?;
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
        rules[1].check()?;
        if self.algorithm == Algorithm::Eda {
            self.validate_eda()?;
        }
        check_all(&rules[2..])?;
        let evaluations = 1 + u64::from(self.population) * u64::from(self.iterations);
        if evaluations > self.max_evaluations {
            return Err(ParamError::Bound {
                field: "optimizer.iterations".into(),
                value: self.iterations.to_string(),
                bound: format!(
                    "1 + population x iterations = {evaluations} evaluations must be at most \
                     optimizer.max_evaluations = {}",
                    self.max_evaluations
                ),
            });
        }
        Ok(())
    }

    /// The simple bounds: population, learning rate, then the rest.
    fn rules(&self) -> Vec<Rule> {
        use Rule::{Int, Real};
        vec![
            Int(
                Bound::int("optimizer.population", 3, 10_000),
                self.population.into(),
            ),
            Real(
                Bound::open("optimizer.learning_rate", 0.0, 1.0, ""),
                self.learning_rate,
            ),
            Int(
                Bound::int("optimizer.iterations", 1, 100_000),
                self.iterations.into(),
            ),
            Real(
                Bound::open("optimizer.search_radius_rad", 0.0, 1.5, "rad"),
                self.search_radius_rad,
            ),
            Real(
                Bound::open("optimizer.initial_sigma_rad", 0.0, 1.0, "rad"),
                self.initial_sigma_rad,
            ),
            Int(Bound::int("optimizer.threads", 1, 64), self.threads.into()),
            Int(
                Bound::int("optimizer.max_evaluations", 1, 100_000_000),
                self.max_evaluations,
            ),
        ]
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

/// Which ROS 2 service wire mapping the node's servers and the `call` clients use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ServiceMappingParam {
    /// rmw_fastrtps style (the request identity in inline QoS): the ROS 2 default RMW.
    Enhanced,
    /// rmw_cyclonedds style (a 16-byte request header before the body).
    Cyclone,
    /// Cyclone when `RMW_IMPLEMENTATION=rmw_cyclonedds_cpp`, else Enhanced.
    #[default]
    Auto,
}

/// The reliability the node offers on `/joint_trajectory` and `/zmp`.
///
/// A reliable writer (ros2-client 0.12 over RustDDS 0.15) holds every sample a matched reliable
/// reader has not acknowledged, up to its window ([`Self::window`]: a lease's worth of samples,
/// at most [`Self::RELIABLE_WINDOW`]), and then
/// refuses every publish, for every reader, until that reader acknowledges or is dropped. A reader
/// that stops acknowledging without leaving (its process stopped, its machine off the network) is
/// dropped only when its participant's lease runs out (10 s for Cyclone DDS, 20 s for Fast DDS by
/// default). So a reliable stream at rate R can be stalled once `window(R) / R` is shorter
/// than such a lease; a best-effort one never.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StreamReliability {
    /// Reliable where the window outlasts [`Self::LEASE_S`] (`servo_rate_hz` up to 273), so that
    /// a reliable subscriber such as joint_trajectory_controller (which cannot match a best-effort
    /// writer) gets the stream; best-effort above, where a stalled reader could stop it.
    #[default]
    Auto,
    /// Always reliable: at rates above 273 Hz a stopped reliable reader can stall the stream
    /// (the node warns at start).
    Reliable,
    /// Always best-effort (the ROS 2 sensor-data convention): no reader can stall the stream, and
    /// only best-effort subscribers match.
    BestEffort,
}

impl StreamReliability {
    /// The largest window a reliable writer of the node has, samples (RustDDS's default resource
    /// limit; the node sets a smaller one where a lease's worth is less, see [`Self::window`]).
    pub const RELIABLE_WINDOW: f64 = 8192.0;
    /// The smallest window, samples: room for the events a slow writer (`/diagnostics` at its
    /// period) publishes between periods.
    pub const MIN_WINDOW: f64 = 64.0;
    /// The longest participant lease a reliable stream must outlast, s.
    pub const LEASE_S: f64 = 30.0;

    /// The window (the writer's `max_samples` resource limit) of a writer publishing at
    /// `rate_hz`: a lease's worth of samples, `LEASE_S x rate_hz`, within [`Self::MIN_WINDOW`,
    /// `Self::RELIABLE_WINDOW`]. RustDDS holds that many samples at most: those a reliable reader
    /// has not acknowledged, and, while no reliable reader acknowledges (none matched, or only
    /// best-effort ones), the newest that many; a lease's worth is all a reader that stops
    /// acknowledging could be sent before it is dropped. At 100 Hz 3,000 samples, not 8,192.
    pub fn window(rate_hz: f64) -> usize {
        (Self::LEASE_S * rate_hz)
            .ceil()
            .clamp(Self::MIN_WINDOW, Self::RELIABLE_WINDOW) as usize
    }

    /// Whether the streams are offered reliable at `rate_hz`.
    pub fn reliable_at(self, rate_hz: f64) -> bool {
        match self {
            StreamReliability::Auto => Self::RELIABLE_WINDOW / rate_hz >= Self::LEASE_S,
            StreamReliability::Reliable => true,
            StreamReliability::BestEffort => false,
        }
    }

    /// The name in the params file.
    pub fn name(self) -> &'static str {
        match self {
            StreamReliability::Auto => "auto",
            StreamReliability::Reliable => "reliable",
            StreamReliability::BestEffort => "best_effort",
        }
    }
}

/// The two concrete mappings (what `auto` resolves to).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mapping {
    /// See [`ServiceMappingParam::Enhanced`].
    Enhanced,
    /// See [`ServiceMappingParam::Cyclone`].
    Cyclone,
}

impl Mapping {
    /// Lower-case name, as in the params file.
    pub fn name(self) -> &'static str {
        match self {
            Mapping::Enhanced => "enhanced",
            Mapping::Cyclone => "cyclone",
        }
    }
}

impl ServiceMappingParam {
    /// The concrete mapping, given the value of `RMW_IMPLEMENTATION` (if set).
    pub fn resolve(self, rmw_implementation: Option<&str>) -> Mapping {
        match self {
            ServiceMappingParam::Enhanced => Mapping::Enhanced,
            ServiceMappingParam::Cyclone => Mapping::Cyclone,
            ServiceMappingParam::Auto => match rmw_implementation.map(str::trim) {
                Some("rmw_cyclonedds_cpp") => Mapping::Cyclone,
                _ => Mapping::Enhanced,
            },
        }
    }

    /// [`Self::resolve`] with this process's environment.
    pub fn resolve_from_env(self) -> Mapping {
        self.resolve(std::env::var("RMW_IMPLEMENTATION").ok().as_deref())
    }
}

/// Chunk compression of a recorded bag.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Compression {
    /// Zstandard (rosbag2's default for MCAP).
    #[default]
    Zstd,
    /// LZ4 frames.
    Lz4,
    /// Uncompressed chunks.
    None,
}

/// The ROS 2 node shell: the servo stream, the services' wire mapping, diagnostics, recording.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeParams {
    /// Servo loop rate, Hz: one `/joint_trajectory` and one `/zmp` message per tick.
    /// Default 100, bounds [1, 1000].
    pub servo_rate_hz: f64,
    /// Points in each `/joint_trajectory` message, point k due at `(k + 1) / servo_rate_hz` s
    /// after the stamp. Default 4: the controller keeps following the plan through three late or
    /// lost messages instead of stopping at the end of a one-point trajectory. Bounds [1, 100].
    pub lookahead_points: u32,
    /// Service wire mapping: `enhanced`, `cyclone` or `auto` (default: from
    /// `RMW_IMPLEMENTATION`).
    pub service_mapping: ServiceMappingParam,
    /// Reliability of `/joint_trajectory` and `/zmp`: `auto` (default: reliable up to 273 Hz,
    /// best-effort above), `reliable` or `best_effort`; see [`StreamReliability`].
    pub stream_reliability: StreamReliability,
    /// Period of `/diagnostics`, s. Default 1.0, bounds [0.1, 60].
    pub diagnostics_period_s: f64,
    /// Real-time (SCHED_FIFO) priority of the servo thread, as ros2_control's controller manager
    /// uses for its loop; 0 keeps the normal scheduler. Default 50, bounds [0, 99]. Needs
    /// CAP_SYS_NICE or an rtprio limit (`ulimit -r`); without either the node warns and runs at
    /// normal priority.
    pub servo_priority: u32,
    /// Record `/joint_trajectory`, `/zmp` and `/diagnostics` as published into this new rosbag2
    /// bag directory (MCAP storage); empty: do not record. `re-gait node --record DIR` sets it.
    pub record_dir: String,
    /// Chunk compression of the recording: `zstd` (default), `lz4` or `none`.
    pub record_compression: Compression,
    /// Target uncompressed size of a recording's chunks, KiB. Default 1024, bounds [16, 65536].
    /// A chunk is also written out at least once a second.
    pub record_chunk_kib: u32,
    /// Sync each finished chunk of a recording, its closed file and each `metadata.yaml` to the
    /// device (`fdatasync`), so a power cut loses at most the chunk being filled. Default true;
    /// false leaves the writing-out to the kernel (cheaper on slow storage such as SD cards, at the
    /// risk of losing the last seconds to tens of seconds on a power cut).
    pub record_fsync: bool,
    /// Wall-clock budget of one `/optimize_gait`, s: when it runs out the optimiser stops after
    /// the iteration under way and the best so far is answered (and applied, with `apply`, only
    /// if feasible), the message saying so. Default 60, bounds [0.1, 3600].
    pub optimize_timeout_s: f64,
    /// Longest controlled shutdown, s: on SIGINT or SIGTERM while walking the node stops as
    /// `/walk false` does (the step under way, a closing step, the settle into the stand), streams
    /// the stand for a few ticks, closes the bag and exits 0; past this budget it stops streaming
    /// wherever the walk is. A second signal exits at once. Default 3, bounds [0.1, 30].
    pub shutdown_timeout_s: f64,
    /// Where `/optimize_gait` keeps the gaits it found (gait files; see
    /// [`crate::app::gait_cache`]): empty (default) for the user's cache directory
    /// (`$XDG_CACHE_HOME/re-gait/gaits`, else `~/.cache/re-gait/gaits`), `off` for no cache, else
    /// the directory.
    pub gait_cache_dir: String,
    /// The torso IMU's topic (`sensor_msgs/Imu`), resolved like the node's other names; empty:
    /// no IMU (no fall detection). Default `imu`.
    pub imu_topic: String,
    /// No IMU reading for longer than this is a stopped IMU: the node falls back to open
    /// loop, s. Default 0.1, bounds [0.005, 10].
    pub imu_timeout_s: f64,
    /// An IMU orientation that turns faster than this between two readings (by their stamps)
    /// is a jump, not a motion: the node falls back to open loop, rad/s. Default 20, bounds
    /// [1, 1000].
    pub imu_max_rate_rad_s: f64,
    /// Trusted IMU readings for this long after a fault close the loop again, s. Default 1,
    /// bounds [0, 60].
    pub imu_recover_s: f64,
    /// The left foot's contact wrench (`geometry_msgs/WrenchStamped`, in the left sole's frame),
    /// resolved like the node's other names, read while the ankle compliance
    /// (`node.stabiliser.cop`) has a gain; empty: none (no centre-of-pressure feedback).
    /// Default `left_foot/wrench`.
    pub left_foot_wrench_topic: String,
    /// The right foot's. Default `right_foot/wrench`.
    pub right_foot_wrench_topic: String,
    /// What a fall is and what the node does then.
    pub fall: FallParams,
    /// The stabiliser: the torso's attitude from the IMU fed back through the ankles and hips.
    pub stabiliser: StabiliserParams,
    /// Touchdown timing from the feet's contact wrenches: early and late footfalls shift the
    /// walk's phase.
    pub touchdown: TouchdownParams,
}

/// Touchdown timing (see [`crate::gait::touchdown`]): with the foot wrench topics, a foot that
/// lands early runs the walk's clock ahead by the time it was early and is held where it met the
/// floor; one still in the air after its planned footfall stops the clock and is lowered until
/// it lands.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TouchdownParams {
    /// Shift the phase at early and late footfalls (reads the foot wrench topics). Default
    /// false.
    pub enabled: bool,
    /// A foot carrying this normal force is on the floor, N. Default 10, bounds [0.1, 1000].
    pub contact_force_n: f64,
    /// A swing foot's contact is an early footfall only this close to the planned touchdown, s.
    /// Default 0.1, bounds [0, 1].
    pub early_window_s: f64,
    /// A footfall within this of the planned one is on time (before it: early; a foot unloaded
    /// this long after it: late), s. Default 0.02, bounds [0, 0.5].
    pub on_time_s: f64,
    /// Longest wait for a late foot, s. Default 0.1, bounds [0, 1].
    pub max_delay_s: f64,
    /// Speed a late foot is lowered at while the walk waits, m/s. Default 0.05, bounds
    /// [0, 0.5].
    pub extend_rate_m_s: f64,
    /// Largest offset of a sole (lowered for a late footfall, held up after an early one), m.
    /// Default 0.008, bounds [0, 0.03].
    pub max_extension_m: f64,
    /// The clock runs at most 1 + this while it catches up an early footfall (and never faster
    /// than 0.9 of the joints' velocity limits allow). Default 1, bounds [0, 3].
    pub max_speedup: f64,
}

impl Default for TouchdownParams {
    fn default() -> Self {
        TouchdownParams {
            enabled: false,
            contact_force_n: 10.0,
            early_window_s: 0.1,
            on_time_s: 0.02,
            max_delay_s: 0.1,
            extend_rate_m_s: 0.05,
            max_extension_m: 0.008,
            max_speedup: 1.0,
        }
    }
}

impl TouchdownParams {
    fn rules(&self) -> Vec<Rule> {
        use Rule::Real;
        vec![
            Real(
                Bound::closed("node.touchdown.contact_force_n", 0.1, 1000.0, "N"),
                self.contact_force_n,
            ),
            Real(
                Bound::closed("node.touchdown.early_window_s", 0.0, 1.0, "s"),
                self.early_window_s,
            ),
            Real(
                Bound::closed("node.touchdown.on_time_s", 0.0, 0.5, "s"),
                self.on_time_s,
            ),
            Real(
                Bound::closed("node.touchdown.max_delay_s", 0.0, 1.0, "s"),
                self.max_delay_s,
            ),
            Real(
                Bound::closed("node.touchdown.extend_rate_m_s", 0.0, 0.5, "m/s"),
                self.extend_rate_m_s,
            ),
            Real(
                Bound::closed("node.touchdown.max_extension_m", 0.0, 0.03, "m"),
                self.max_extension_m,
            ),
            Real(
                Bound::closed("node.touchdown.max_speedup", 0.0, 3.0, ""),
                self.max_speedup,
            ),
        ]
    }

    /// The timing's settings.
    pub fn settings(&self) -> crate::gait::touchdown::TouchdownSettings {
        crate::gait::touchdown::TouchdownSettings {
            contact_force_n: self.contact_force_n,
            early_window_s: self.early_window_s,
            on_time_s: self.on_time_s,
            max_delay_s: self.max_delay_s,
            extend_rate_m_s: self.extend_rate_m_s,
            max_extension_m: self.max_extension_m,
            max_speedup: self.max_speedup,
        }
    }
}

/// The stabiliser's settings (see [`crate::gait::stabilise`]): gains per axis and place,
/// the largest correction and its fastest change.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StabiliserParams {
    /// Feed the IMU back (while the loop is closed); false: open loop always. Default true.
    pub enabled: bool,
    /// Pitch gains.
    pub pitch: AxisGains,
    /// Roll gains.
    pub roll: AxisGains,
    /// Largest correction of one joint, rad. Default 0.1, bounds [0, 0.5].
    pub max_correction_rad: f64,
    /// Fastest change of a correction, rad/s. Default 1, bounds [0.01, 5].
    pub max_rate_rad_s: f64,
    /// Attitude errors within this are not corrected (the excess of a larger one is), rad.
    /// Default 0.02, bounds [0, 0.2].
    pub deadband_rad: f64,
    /// The stance ankle's compliance to the measured centre of pressure (with the foot wrench
    /// topics).
    pub cop: CopParams,
}

/// The stance ankle's compliance: the sole turned away from where the measured centre of
/// pressure is ahead of the plan's, at `gain_rad_s_per_m` per metre of difference, leaking back
/// with `leak_s`, at most `max_rad`; only while the stance foot carries `min_force_n`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CopParams {
    /// rad/s of sole turn (roll) per m of centre-of-pressure difference sideways. Default 0
    /// (off: over three floors of steps it did not walk more of them than the attitude feedback
    /// alone; docs/interface.md), bounds [0, 200].
    pub roll_gain_rad_s_per_m: f64,
    /// The same in pitch, per m forward or back. Default 0 (off), bounds [0, 200].
    pub pitch_gain_rad_s_per_m: f64,
    /// Differences within this are not fed back (the excess of a larger one is), m. Default
    /// 0.01, bounds [0, 0.05].
    pub deadband_m: f64,
    /// Time constant of the return to no turn, s. Default 0.5, bounds [0.01, 10].
    pub leak_s: f64,
    /// Largest turn, rad. Default 0.1, bounds [0, 0.5].
    pub max_rad: f64,
    /// Normal force under which the stance foot's reading is not used, N. Default 5, bounds
    /// [0.1, 1000].
    pub min_force_n: f64,
}

impl Default for CopParams {
    fn default() -> Self {
        CopParams {
            roll_gain_rad_s_per_m: 0.0,
            pitch_gain_rad_s_per_m: 0.0,
            deadband_m: 0.01,
            leak_s: 0.5,
            max_rad: 0.1,
            min_force_n: 5.0,
        }
    }
}

/// The gains of one axis: rad of joint correction per rad of attitude error (`_p`) and per
/// rad/s of rate error (`_d`), at the ankles and at the hips. Bounds [0, 5] and [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AxisGains {
    /// Ankle, per rad.
    pub ankle_p: f64,
    /// Ankle, per rad/s.
    pub ankle_d: f64,
    /// Hip, per rad.
    pub hip_p: f64,
    /// Hip, per rad/s.
    pub hip_d: f64,
}

impl Default for AxisGains {
    fn default() -> Self {
        AxisGains {
            ankle_p: 1.0,
            ankle_d: 0.05,
            hip_p: 0.3,
            hip_d: 0.0,
        }
    }
}

impl Default for StabiliserParams {
    fn default() -> Self {
        StabiliserParams {
            enabled: true,
            pitch: AxisGains::default(),
            roll: AxisGains::default(),
            max_correction_rad: 0.1,
            max_rate_rad_s: 1.0,
            deadband_rad: 0.02,
            cop: CopParams::default(),
        }
    }
}

impl StabiliserParams {
    /// The bounds of `node.stabiliser`.
    fn rules(&self) -> Vec<Rule> {
        use Rule::Real;
        let mut v = vec![
            Real(
                Bound::closed("node.stabiliser.max_correction_rad", 0.0, 0.5, "rad"),
                self.max_correction_rad,
            ),
            Real(
                Bound::closed("node.stabiliser.max_rate_rad_s", 0.01, 5.0, "rad/s"),
                self.max_rate_rad_s,
            ),
            Real(
                Bound::closed("node.stabiliser.deadband_rad", 0.0, 0.2, "rad"),
                self.deadband_rad,
            ),
            Real(
                Bound::closed(
                    "node.stabiliser.cop.roll_gain_rad_s_per_m",
                    0.0,
                    200.0,
                    "rad/s/m",
                ),
                self.cop.roll_gain_rad_s_per_m,
            ),
            Real(
                Bound::closed(
                    "node.stabiliser.cop.pitch_gain_rad_s_per_m",
                    0.0,
                    200.0,
                    "rad/s/m",
                ),
                self.cop.pitch_gain_rad_s_per_m,
            ),
            Real(
                Bound::closed("node.stabiliser.cop.deadband_m", 0.0, 0.05, "m"),
                self.cop.deadband_m,
            ),
            Real(
                Bound::closed("node.stabiliser.cop.leak_s", 0.01, 10.0, "s"),
                self.cop.leak_s,
            ),
            Real(
                Bound::closed("node.stabiliser.cop.max_rad", 0.0, 0.5, "rad"),
                self.cop.max_rad,
            ),
            Real(
                Bound::closed("node.stabiliser.cop.min_force_n", 0.1, 1000.0, "N"),
                self.cop.min_force_n,
            ),
        ];
        for (names, g) in [
            (
                [
                    "node.stabiliser.pitch.ankle_p",
                    "node.stabiliser.pitch.ankle_d",
                    "node.stabiliser.pitch.hip_p",
                    "node.stabiliser.pitch.hip_d",
                ],
                self.pitch,
            ),
            (
                [
                    "node.stabiliser.roll.ankle_p",
                    "node.stabiliser.roll.ankle_d",
                    "node.stabiliser.roll.hip_p",
                    "node.stabiliser.roll.hip_d",
                ],
                self.roll,
            ),
        ] {
            v.push(Real(Bound::closed(names[0], 0.0, 5.0, ""), g.ankle_p));
            v.push(Real(Bound::closed(names[1], 0.0, 1.0, "s"), g.ankle_d));
            v.push(Real(Bound::closed(names[2], 0.0, 5.0, ""), g.hip_p));
            v.push(Real(Bound::closed(names[3], 0.0, 1.0, "s"), g.hip_d));
        }
        v
    }

    /// The stabiliser's settings.
    pub fn settings(&self) -> crate::gait::stabilise::StabiliserSettings {
        use crate::gait::stabilise::Gains;
        let g = |p, d| Gains { p, d };
        crate::gait::stabilise::StabiliserSettings {
            pitch_ankle: g(self.pitch.ankle_p, self.pitch.ankle_d),
            pitch_hip: g(self.pitch.hip_p, self.pitch.hip_d),
            roll_ankle: g(self.roll.ankle_p, self.roll.ankle_d),
            roll_hip: g(self.roll.hip_p, self.roll.hip_d),
            max_correction_rad: self.max_correction_rad,
            max_rate_rad_s: self.max_rate_rad_s,
            deadband_rad: self.deadband_rad,
            cop_roll_gain_rad_s_per_m: self.cop.roll_gain_rad_s_per_m,
            cop_pitch_gain_rad_s_per_m: self.cop.pitch_gain_rad_s_per_m,
            cop_deadband_m: self.cop.deadband_m,
            cop_leak_s: self.cop.leak_s,
            cop_max_rad: self.cop.max_rad,
        }
    }
}

/// What the node does when the robot falls: how it tells (the IMU's tilt and tilting rate) and
/// where it puts the joints.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FallParams {
    /// Torso tilt past which the robot has fallen, rad. Default 0.5 (29 degrees), bounds
    /// [0.05, 1.5].
    pub tilt_rad: f64,
    /// Roll and pitch rate of the torso past which it has fallen, rad/s. Default 3, bounds
    /// [0.1, 50].
    pub rate_rad_s: f64,
    /// Tilt under which it stands again (`/reset` is accepted), rad. Default 0.15, bounds
    /// [0.01, tilt_rad).
    pub upright_rad: f64,
    /// `crouch` or `limp`; see [`FallResponse`].
    pub response: FallResponse,
    /// How much lower than the stand the crouch puts the pelvis, m. Default 0.06, bounds
    /// [0, 0.15].
    pub crouch_drop_m: f64,
}

impl Default for FallParams {
    fn default() -> Self {
        FallParams {
            tilt_rad: 0.5,
            rate_rad_s: 3.0,
            upright_rad: 0.15,
            response: FallResponse::Crouch,
            crouch_drop_m: 0.06,
        }
    }
}

impl FallParams {
    /// The simple bounds of `node.fall`.
    fn rules(&self) -> Vec<Rule> {
        use Rule::Real;
        vec![
            Real(
                Bound::closed("node.fall.tilt_rad", 0.05, 1.5, "rad"),
                self.tilt_rad,
            ),
            Real(
                Bound::closed("node.fall.rate_rad_s", 0.1, 50.0, "rad/s"),
                self.rate_rad_s,
            ),
            Real(
                Bound::closed("node.fall.upright_rad", 0.01, 1.5, "rad"),
                self.upright_rad,
            ),
            Real(
                Bound::closed("node.fall.crouch_drop_m", 0.0, 0.15, "m"),
                self.crouch_drop_m,
            ),
        ]
    }

    /// The bound between two of them (the simple ones are in the node's rules).
    fn validate(&self) -> Result<(), ParamError> {
        if self.upright_rad >= self.tilt_rad {
            return Err(ParamError::Bound {
                field: "node.fall.upright_rad".into(),
                value: self.upright_rad.to_string(),
                bound: format!(
                    "must be below node.fall.tilt_rad = {} rad (upright again under it)",
                    self.tilt_rad
                ),
            });
        }
        Ok(())
    }
}

/// Where the joints go when the robot falls.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FallResponse {
    /// Stream a crouch (the stand with the pelvis `crouch_drop_m` lower), reached from where the
    /// stream was at a quarter of each joint's velocity limit through the same guard as every
    /// setpoint, and hold it.
    #[default]
    Crouch,
    /// Stop streaming. Position servos then hold the last setpoint they got (what
    /// joint_trajectory_controller does at the end of a trajectory); they are not unpowered.
    Limp,
}

impl FallResponse {
    /// Its name in the params file.
    pub fn name(self) -> &'static str {
        match self {
            FallResponse::Crouch => "crouch",
            FallResponse::Limp => "limp",
        }
    }
}

impl Default for NodeParams {
    fn default() -> Self {
        NodeParams {
            servo_rate_hz: 100.0,
            lookahead_points: 4,
            service_mapping: ServiceMappingParam::Auto,
            stream_reliability: StreamReliability::Auto,
            diagnostics_period_s: 1.0,
            servo_priority: 50,
            record_dir: String::new(),
            record_compression: Compression::Zstd,
            record_chunk_kib: 1024,
            record_fsync: true,
            optimize_timeout_s: 60.0,
            shutdown_timeout_s: 3.0,
            gait_cache_dir: String::new(),
            imu_topic: "imu".into(),
            imu_timeout_s: 0.1,
            imu_max_rate_rad_s: 20.0,
            imu_recover_s: 1.0,
            left_foot_wrench_topic: "left_foot/wrench".into(),
            right_foot_wrench_topic: "right_foot/wrench".into(),
            fall: FallParams::default(),
            stabiliser: StabiliserParams::default(),
            touchdown: TouchdownParams::default(),
        }
    }
}

impl NodeParams {
    /// Check every bound.
    fn validate(&self) -> Result<(), ParamError> {
        check_all(&self.rules())?;
        self.fall.validate()
    }

    /// The bounds of the `node` section.
    fn rules(&self) -> Vec<Rule> {
        use Rule::{Int, Real};
        vec![
            Real(
                Bound::closed("node.servo_rate_hz", 1.0, 1000.0, "Hz"),
                self.servo_rate_hz,
            ),
            Int(
                Bound::int("node.lookahead_points", 1, 100),
                self.lookahead_points.into(),
            ),
            Int(
                Bound::int("node.servo_priority", 0, 99),
                self.servo_priority.into(),
            ),
            Int(
                Bound::int("node.record_chunk_kib", 16, 65_536),
                self.record_chunk_kib.into(),
            ),
            Real(
                Bound::closed("node.diagnostics_period_s", 0.1, 60.0, "s"),
                self.diagnostics_period_s,
            ),
            Real(
                Bound::closed("node.optimize_timeout_s", 0.1, 3600.0, "s"),
                self.optimize_timeout_s,
            ),
            Real(
                Bound::closed("node.shutdown_timeout_s", 0.1, 30.0, "s"),
                self.shutdown_timeout_s,
            ),
            Real(
                Bound::closed("node.imu_timeout_s", 0.005, 10.0, "s"),
                self.imu_timeout_s,
            ),
            Real(
                Bound::closed("node.imu_max_rate_rad_s", 1.0, 1000.0, "rad/s"),
                self.imu_max_rate_rad_s,
            ),
            Real(
                Bound::closed("node.imu_recover_s", 0.0, 60.0, "s"),
                self.imu_recover_s,
            ),
        ]
        .into_iter()
        .chain(self.fall.rules())
        .chain(self.stabiliser.rules())
        .chain(self.touchdown.rules())
        .collect()
    }
}

/// Everything under `re_gait: ros__parameters:`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// The URDF file; empty: the embedded Robo-Erectus; `embedded:robo_erectus` or
    /// `embedded:re_sagittal7`: a robot built into the program
    /// ([`super::pipeline::EMBEDDED_ROBOTS`]). A file path must name an existing file.
    pub urdf: String,
    /// The standing pose.
    pub stand: StandParams,
    /// Step timing and geometry.
    pub gait: GaitSpec,
    /// The cost, the balance constraint and the servo model.
    pub cost: CostSettings,
    /// The optimiser.
    pub optimizer: OptimizerParams,
    /// The node's own settings (servo rate, look-ahead, service mapping, recording).
    pub node: NodeParams,
    /// The ROS 2 convention's `use_sim_time` (`-p use_sim_time:=true`): the servo loop ticks on
    /// the simulated time of `/clock` (`rosgraph_msgs/Clock`) instead of the monotonic clock, and
    /// stamps with it; until a `/clock` arrives nothing is streamed. Default false.
    pub use_sim_time: bool,
    /// The robot's roles: the legs' joints, the mirror pairs, the sole frames and the sole
    /// rectangle. Absent: the names of the checked-in URDFs ([`RobotRoles::conventional`]); a
    /// section's missing keys take `urdf/robo_erectus.urdf`'s names ([`RobotRoles::default`]).
    /// Checked against the URDF when the gait context is built.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robot: Option<RobotRoles>,
}

/// The bounds of the `robot` section that need no URDF: names are not empty, the sole rectangle
/// is a rectangle.
fn validate_robot(r: &RobotRoles) -> Result<(), ParamError> {
    let named = |field: String, name: &str| {
        if name.trim().is_empty() {
            Err(ParamError::Bound {
                field,
                value: format!("{name:?}"),
                bound: "must name a joint or link of the URDF".into(),
            })
        } else {
            Ok(())
        }
    };
    for (leg, joints) in [("left_leg", &r.left_leg), ("right_leg", &r.right_leg)] {
        for (k, j) in joints.iter().enumerate() {
            if let Some(j) = j {
                named(format!("robot.{leg}[{k}]"), j)?;
            }
        }
    }
    named("robot.left_sole".into(), &r.left_sole)?;
    named("robot.right_sole".into(), &r.right_sole)?;
    for (i, pair) in r.mirror.iter().enumerate() {
        for (k, j) in pair.iter().enumerate() {
            named(format!("robot.mirror[{i}][{k}]"), j)?;
        }
    }
    for (field, j) in [
        ("robot.left_arm_swing", &r.left_arm_swing),
        ("robot.right_arm_swing", &r.right_arm_swing),
    ] {
        if let Some(j) = j {
            named(field.into(), j)?;
        }
    }
    if let Some(rect) = &r.sole_rectangle {
        check_open(
            "robot.sole_rectangle.length_m",
            rect.length_m,
            0.0,
            1.0,
            "m",
        )?;
        check_open("robot.sole_rectangle.width_m", rect.width_m, 0.0, 1.0, "m")?;
        check(
            "robot.sole_rectangle.center_m[0]",
            rect.center_m[0],
            -1.0,
            1.0,
            "m",
        )?;
        check(
            "robot.sole_rectangle.center_m[1]",
            rect.center_m[1],
            -1.0,
            1.0,
            "m",
        )?;
    }
    Ok(())
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct Inner {
    #[serde(rename = "ros__parameters")]
    ros_parameters: Params,
}

/// The keys the node's section may have at the top of the file.
const NODE_KEYS: [&str; 3] = ["re_gait", "/re_gait", "/**"];

/// The file: the node's section under its name, written as ROS 2 accepts it (`re_gait`,
/// `/re_gait`, or the wildcard `/**`).
#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(alias = "/re_gait", alias = "/**")]
    re_gait: Inner,
}

impl Params {
    /// Check every bound.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_all(&self.stand_rules())?;
        super::pipeline::check_urdf_value(&self.urdf)?;
        check_all(&gait_rules(&self.gait))?;
        check_all(&cost_rules(&self.cost))?;
        self.optimizer.validate()?;
        self.node.validate()?;
        self.robot.as_ref().map_or(Ok(()), validate_robot)
    }

    fn stand_rules(&self) -> Vec<Rule> {
        vec![Rule::Real(
            Bound::closed("stand.pelvis_drop_m", 0.0, 0.15, "m"),
            self.stand.pelvis_drop_m,
        )]
    }

    /// Every simple bound the validation checks (the cross-field rules, such as Q < P, are not
    /// among them), by field.
    pub fn bounds() -> Vec<Bound<'static>> {
        let p = Params::default();
        [
            p.stand_rules(),
            gait_rules(&p.gait),
            cost_rules(&p.cost),
            p.optimizer.rules(),
            p.node.rules(),
        ]
        .iter()
        .flatten()
        .map(Rule::bound)
        .collect()
    }

    /// The tree's leaves by dotted name (`gait.step_length_m`), in the file's order: every
    /// scalar, and every sequence of scalars as one leaf (`robot.left_leg`); a sequence of
    /// sequences or mappings is named item by item (`robot.mirror.0`).
    pub fn leaves(&self) -> Result<Vec<(String, serde_yaml::Value)>, ParamError> {
        let tree = serde_yaml::to_value(self).map_err(|e| ParamError::File {
            path: "(params being listed)".into(),
            message: e.to_string(),
        })?;
        let mut out = Vec::new();
        collect_leaves(String::new(), tree, &mut out);
        Ok(out)
    }

    /// These parameters with the leaves `changes` names set (by dotted name, as
    /// [`Self::leaves`] gives them), validated as a params file is; `origin` names the source
    /// in errors. A name the tree does not have, a value of the wrong type or out of bounds is
    /// refused, naming it, and nothing is changed.
    pub fn with_changes(
        &self,
        changes: &[(String, serde_yaml::Value)],
        origin: &str,
    ) -> Result<Params, ParamError> {
        let mut tree = serde_yaml::to_value(self).map_err(|e| ParamError::File {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        for (name, value) in changes {
            let slot = leaf_mut(&mut tree, name)
                .ok_or_else(|| ParamError::Unknown { name: name.clone() })?;
            *slot = value.clone();
        }
        let p: Params = serde_yaml::from_value(tree).map_err(|e| ParamError::File {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        p.validate()?;
        Ok(p)
    }

    /// The robot's roles for `robot`: the `robot` section, or without one the names of the
    /// checked-in URDFs as far as `robot` has them.
    pub fn roles(&self, robot: &Robot) -> RobotRoles {
        self.robot
            .clone()
            .unwrap_or_else(|| RobotRoles::conventional(robot))
    }

    /// Parse params-file text and validate it.
    pub fn from_yaml(text: &str, origin: &str) -> Result<Params, ParamError> {
        let error = |message: String| ParamError::File {
            path: origin.to_string(),
            message,
        };
        let doc: serde_yaml::Value =
            serde_yaml::from_str(text).map_err(|e| error(e.to_string()))?;
        let named = doc
            .as_mapping()
            .is_some_and(|m| NODE_KEYS.iter().any(|k| m.contains_key(*k)));
        if !named {
            return Err(error(
                "expected the node's section at the top: `re_gait:` (or `/re_gait:`, `/**:`) \
                 with `ros__parameters:` under it"
                    .into(),
            ));
        }
        // Parsed again from the text, so errors keep their line and column.
        let f: File = serde_yaml::from_str(text).map_err(|e| error(e.to_string()))?;
        f.re_gait.ros_parameters.validate()?;
        Ok(f.re_gait.ros_parameters)
    }

    /// Read and validate a params file.
    pub fn from_file(path: &Path) -> Result<Params, ParamError> {
        let text = std::fs::read_to_string(path).map_err(|e| ParamError::Read {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Params::from_yaml(&text, &path.display().to_string())
    }

    /// As params-file text.
    pub fn to_yaml(&self) -> Result<String, ParamError> {
        let f = File {
            re_gait: Inner {
                ros_parameters: self.clone(),
            },
        };
        serde_yaml::to_string(&f).map_err(|e| ParamError::File {
            path: "(params being written)".into(),
            message: e.to_string(),
        })
    }

    /// The paper's reproduction setting: the 7-link model, PBILc with P = 40, Q = 20,
    /// alpha = 0.01, 200 iterations, s_n = 10 samples per gait (5 per step), sagittal balance,
    /// and the paper's idealisations: no servo model, no posture bound, no landing clearance.
    pub fn paper() -> Params {
        let mut p = Params {
            urdf: "embedded:re_sagittal7".into(),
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

fn is_scalar(v: &serde_yaml::Value) -> bool {
    !matches!(
        v,
        serde_yaml::Value::Sequence(_) | serde_yaml::Value::Mapping(_)
    )
}

fn collect_leaves(name: String, v: serde_yaml::Value, out: &mut Vec<(String, serde_yaml::Value)>) {
    let join = |key: String| {
        if name.is_empty() {
            key
        } else {
            format!("{name}.{key}")
        }
    };
    match v {
        serde_yaml::Value::Mapping(m) => {
            for (k, v) in m {
                let key = match k {
                    serde_yaml::Value::String(s) => s,
                    other => serde_yaml::to_string(&other)
                        .unwrap_or_default()
                        .trim()
                        .into(),
                };
                collect_leaves(join(key), v, out);
            }
        }
        serde_yaml::Value::Sequence(items) if !items.iter().all(is_scalar) => {
            for (i, v) in items.into_iter().enumerate() {
                collect_leaves(join(i.to_string()), v, out);
            }
        }
        leaf => out.push((name, leaf)),
    }
}

/// The leaf at the dotted `name` (an index for a sequence's item).
fn leaf_mut<'a>(tree: &'a mut serde_yaml::Value, name: &str) -> Option<&'a mut serde_yaml::Value> {
    let mut at = tree;
    for key in name.split('.') {
        at = match at {
            serde_yaml::Value::Sequence(items) => items.get_mut(key.parse::<usize>().ok()?)?,
            serde_yaml::Value::Mapping(m) => m.get_mut(key)?,
            _ => return None,
        };
    }
    Some(at)
}

/// The sections of the tree a running node lets `ros2 param set` change: they are read afresh
/// at the start of each optimisation.
pub const RUN_TIME_SECTIONS: [&str; 3] = ["gait", "cost", "optimizer"];

/// Why the leaf `name` cannot change while the node runs, or `None` if it can (see
/// [`RUN_TIME_SECTIONS`]).
pub fn fixed_at_start(name: &str) -> Option<String> {
    let section = name.split('.').next().unwrap_or_default();
    match name {
        "cost.servo_stall_error_rad" | "cost.rotor_inertia_kg_m2" => Some(format!(
            "{name} is fixed at start: the servo model also turns the streamed gait into \
             commands, so the stream and the optimiser must share it"
        )),
        _ if RUN_TIME_SECTIONS.contains(&section) => None,
        _ => Some(format!(
            "{name} is fixed at start (only the gait, cost and optimizer settings change while \
             the node runs); restart the node with the new value"
        )),
    }
}

/// The parameters as they stand, shared between whoever changes them while the node runs (its
/// parameter services) and whoever reads them (the optimiser, at the start of each run).
#[derive(Clone, Debug, Default)]
pub struct SharedParams(std::sync::Arc<std::sync::RwLock<Params>>);

impl SharedParams {
    /// A handle on `p`.
    pub fn new(p: Params) -> SharedParams {
        SharedParams(std::sync::Arc::new(std::sync::RwLock::new(p)))
    }

    /// A copy of the parameters now.
    pub fn get(&self) -> Params {
        self.0
            .read()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone()
    }

    /// Apply `changes` as [`Params::with_changes`] does, all or none; the parameters after.
    pub fn change(&self, changes: &[(String, serde_yaml::Value)]) -> Result<Params, ParamError> {
        let mut p = self
            .0
            .write()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let next = p.with_changes(changes, "the parameters set")?;
        *p = next.clone();
        Ok(next)
    }
}

/// The DDS domain from the value of `ROS_DOMAIN_ID` (unset or empty: 0), as ROS 2 reads it.
pub fn domain_id(value: Option<&str>) -> Result<u16, ParamError> {
    let v = match value.map(str::trim) {
        None | Some("") => return Ok(0),
        Some(v) => v,
    };
    match v.parse::<u16>() {
        Ok(d) if d <= 232 => Ok(d),
        _ => Err(ParamError::Env {
            name: "ROS_DOMAIN_ID",
            value: v.to_string(),
            expected: "an integer in [0, 232]",
        }),
    }
}

/// [`domain_id`] from this process's environment.
pub fn domain_id_from_env() -> Result<u16, ParamError> {
    domain_id(std::env::var("ROS_DOMAIN_ID").ok().as_deref())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Params, ParamError> {
        Params::from_yaml(text, "test")
    }

    #[test]
    fn defaults_are_valid() {
        Params::default().validate().expect("valid defaults");
    }

    #[test]
    fn reads_the_node_section_beside_the_others() {
        let p = parse(
            "re_gait:\n  ros__parameters:\n    gait: {step_length_m: 0.05}\n    node:\n      \
             servo_rate_hz: 1000\n      service_mapping: cyclone\n",
        )
        .expect("parses");
        assert_eq!(p.node.servo_rate_hz, 1000.0);
        assert_eq!(p.node.service_mapping, ServiceMappingParam::Cyclone);
        assert_eq!(p.node.lookahead_points, 4);
        assert_eq!(p.gait.step_length_m, 0.05);
    }

    #[test]
    fn every_node_name_ros_accepts() {
        for key in ["re_gait", "/re_gait", "/**"] {
            let p = parse(&format!(
                "{key}:\n  ros__parameters:\n    node: {{servo_rate_hz: 250}}\n"
            ))
            .unwrap_or_else(|e| panic!("{key}: {e}"));
            assert_eq!(p.node.servo_rate_hz, 250.0, "{key}");
        }
        assert_eq!(
            parse("/re_gait:\n  ros__parameters: {}\n").expect("parses"),
            Params::default()
        );
    }

    #[test]
    fn unknown_key_is_named() {
        let e = parse("re_gait:\n  ros__parameters:\n    node:\n      servo_rate: 100\n")
            .expect_err("unknown key")
            .to_string();
        assert!(e.contains("node") && e.contains("servo_rate"), "{e}");
    }

    #[test]
    fn wrong_shape_is_explained() {
        for text in ["- 1\n- 2\n", "other_node:\n  ros__parameters: {}\n"] {
            let e = parse(text).expect_err("no re_gait section").to_string();
            assert!(e.contains("re_gait"), "{e}");
        }
        assert!(parse("re_gait: [").is_err());
    }

    #[test]
    fn node_bounds_name_field_and_range() {
        let with = |f: fn(&mut NodeParams)| {
            let mut p = Params::default();
            f(&mut p.node);
            p.validate().expect_err("out of range").to_string()
        };
        for (msg, field) in [
            (with(|n| n.servo_rate_hz = 1500.0), "node.servo_rate_hz"),
            (with(|n| n.servo_rate_hz = f64::NAN), "node.servo_rate_hz"),
            (with(|n| n.lookahead_points = 0), "node.lookahead_points"),
            (
                with(|n| n.diagnostics_period_s = 0.0),
                "node.diagnostics_period_s",
            ),
            (with(|n| n.servo_priority = 100), "node.servo_priority"),
            (with(|n| n.record_chunk_kib = 8), "node.record_chunk_kib"),
        ] {
            assert!(msg.contains(field) && msg.contains('['), "{msg}");
        }
    }

    #[test]
    fn fall_bounds_name_the_field() {
        let with_node = |f: fn(&mut NodeParams)| {
            let mut p = Params::default();
            f(&mut p.node);
            p.validate().expect_err("out of range").to_string()
        };
        let with = |f: fn(&mut FallParams)| {
            let mut p = Params::default();
            f(&mut p.node.fall);
            p.validate().expect_err("out of range").to_string()
        };
        for (msg, field, bound) in [
            (
                with(|f| f.tilt_rad = 2.0),
                "node.fall.tilt_rad",
                "[0.05, 1.5]",
            ),
            (
                with(|f| f.rate_rad_s = 0.0),
                "node.fall.rate_rad_s",
                "[0.1, 50]",
            ),
            (
                with(|f| f.upright_rad = 0.6),
                "node.fall.upright_rad",
                "below node.fall.tilt_rad = 0.5",
            ),
            (
                with(|f| f.crouch_drop_m = -0.01),
                "node.fall.crouch_drop_m",
                "[0, 0.15]",
            ),
        ] {
            assert!(msg.contains(field) && msg.contains(bound), "{msg}");
        }
        let p = parse(
            "re_gait:\n  ros__parameters:\n    node:\n      imu_topic: /torso/imu\n      \
             fall: {response: limp, tilt_rad: 0.7}\n",
        )
        .expect("valid");
        assert_eq!(p.node.fall.response, FallResponse::Limp);
        assert_eq!(p.node.fall.tilt_rad, 0.7);
        for (msg, field, bound) in [
            (
                with_node(|n| n.imu_timeout_s = 0.0),
                "node.imu_timeout_s",
                "[0.005, 10]",
            ),
            (
                with_node(|n| n.imu_max_rate_rad_s = 0.5),
                "node.imu_max_rate_rad_s",
                "[1, 1000]",
            ),
            (
                with_node(|n| n.imu_recover_s = -1.0),
                "node.imu_recover_s",
                "[0, 60]",
            ),
        ] {
            assert!(msg.contains(field) && msg.contains(bound), "{msg}");
        }
        assert_eq!(p.node.imu_topic, "/torso/imu");
        assert!(
            parse("re_gait:\n  ros__parameters:\n    node:\n      fall: {response: flop}\n")
                .is_err()
        );
    }

    #[test]
    fn record_fsync_is_a_bool_on_by_default() {
        assert!(Params::default().node.record_fsync);
        let p = parse("re_gait:\n  ros__parameters:\n    node:\n      record_fsync: false\n")
            .expect("false is valid");
        assert!(!p.node.record_fsync);
        let e = parse("re_gait:\n  ros__parameters:\n    node:\n      record_fsync: 3\n")
            .expect_err("not a bool")
            .to_string();
        assert!(e.contains("record_fsync") && e.contains("bool"), "{e}");
    }

    #[test]
    fn mapping_follows_rmw_implementation_when_auto() {
        let auto = ServiceMappingParam::Auto;
        assert_eq!(auto.resolve(None), Mapping::Enhanced);
        assert_eq!(auto.resolve(Some("rmw_fastrtps_cpp")), Mapping::Enhanced);
        assert_eq!(auto.resolve(Some("rmw_cyclonedds_cpp")), Mapping::Cyclone);
        assert_eq!(
            ServiceMappingParam::Enhanced.resolve(Some("rmw_cyclonedds_cpp")),
            Mapping::Enhanced
        );
    }

    #[test]
    fn domain_id_as_ros_reads_it() {
        assert_eq!(domain_id(None).expect("unset"), 0);
        assert_eq!(domain_id(Some("")).expect("empty"), 0);
        assert_eq!(domain_id(Some("42")).expect("42"), 42);
        assert!(domain_id(Some("233")).is_err());
        assert!(domain_id(Some("x")).is_err());
    }

    /// `auto` is reliable exactly while the largest window, 8192 samples, outlasts a 30 s lease:
    /// 8192 / 30 = 273.07 Hz; the window is a lease's worth up to there, 8192 above, 64 at least.
    #[test]
    fn auto_reliability_follows_the_window() {
        assert_eq!(StreamReliability::window(100.0), 3000);
        assert_eq!(StreamReliability::window(273.0), 8190);
        assert_eq!(StreamReliability::window(274.0), 8192);
        assert_eq!(StreamReliability::window(1000.0), 8192);
        assert_eq!(StreamReliability::window(1.0), 64);
        assert_eq!(StreamReliability::window(10.0), 300);
        let auto = StreamReliability::Auto;
        assert!(auto.reliable_at(100.0) && auto.reliable_at(273.0));
        assert!(!auto.reliable_at(274.0) && !auto.reliable_at(1000.0));
        assert!(StreamReliability::Reliable.reliable_at(1000.0));
        assert!(!StreamReliability::BestEffort.reliable_at(1.0));
        let p: NodeParams =
            serde_yaml::from_str("stream_reliability: best_effort\n").expect("parse");
        assert_eq!(p.stream_reliability, StreamReliability::BestEffort);
        assert!(serde_yaml::from_str::<NodeParams>("stream_reliability: sometimes\n").is_err());
    }
}

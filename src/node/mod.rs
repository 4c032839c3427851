//! The ROS 2 node `re_gait`: the thin shell around the gait. It owns the DDS side and four
//! threads:
//!
//! - **servo** ([`servo`]): the fixed-rate stream of `/joint_trajectory` and `/zmp`;
//! - **clock** ([`clock`], with `use_sim_time` only): hands the `/clock` readings to the servo
//!   loop, which then ticks on simulated time;
//! - **optimiser** ([`services::Worker`]): runs `/optimize_gait` requests and the goals of the
//!   `/optimize_gait` action ([`action`]), one at a time;
//! - **spinner**: ros2-client's background work (graph discovery, `/clock`);
//! - **parameters** ([`parameters`]): the ROS 2 parameter services, the params tree as parameters;
//! - **the caller's thread**: answers `/walk`, `/reset`, `/optimize_gait` (the service and the
//!   action's goals, cancels, results and feedback) and publishes `/diagnostics`
//!   ([`diagnostics`]), waiting on a mio poll, until [`Shutdown::request`].
//!
//! Nothing here is computed: the walker ([`crate::gait::Walker`]) says what to stream and the
//! supplied [`GaitOptimiser`] what to optimise.

mod action;
mod clock;
pub mod config;
pub(crate) mod diagnostics;
mod fall;
mod feed;
mod feet;
mod guard;
mod parameters;
mod recording;
pub(crate) mod services;
pub(crate) mod servo;

pub use config::{Mapping, NodeParams, ServiceMappingParam};
pub use ros2_client::log::LogLevel;
pub use services::{GaitOptimiser, Optimised};
pub use servo::WalkerChange;

use crate::app::params::{SharedParams, StreamReliability};
use crate::exec;
use crate::gait::fall::FallLimits;
use crate::gait::{GaitPlan, WalkState, Walker};
use crate::model::Side;
use crate::msgs::{
    Clock, DiagnosticArray, Imu, JointTrajectory, OptimizeGait, OptimizeGaitRequest,
    OptimizeGaitResponse, RosMessage, RosService, SetBool, SetBoolRequest, SetBoolResponse, Time,
    Trigger, TriggerRequest, TriggerResponse, WrenchStamped, ZmpState,
};
use ros2_client::dds::rustdds::TopicKind;
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token, Waker};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::ros2::{QosPolicies, QosPolicyBuilder, policy};
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, Node, NodeLoggingHandle, NodeName, NodeOptions,
    Publisher, QosProfile, RosoutRaw, Server, ServiceMapping, ServiceTypeName,
};
use services::Origin;
use servo::{ServoCommand, ServoStats, Shared};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Sender};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// The ROS 2 node name.
pub(crate) const NODE_NAME: &str = "re_gait";

/// Malformed requests read in one wake-up before the loop yields (each is logged and dropped;
/// the bound keeps a flood of them from holding the node's thread).
const MALFORMED_PER_WAKE: u32 = 100;

const WALK: Token = Token(1);
const OPTIMIZE: Token = Token(2);
const WAKE: Token = Token(3);
const RESET: Token = Token(4);

/// Why the node could not run.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// A parameter or environment variable is bad.
    #[error(transparent)]
    Config(#[from] crate::app::params::ParamError),
    /// The recording cannot be started.
    #[error("--record: {0}")]
    Record(String),
    /// The servo rate and the look-ahead ask for more than this machine can sample in a tick.
    #[error("{0}")]
    TickBudget(String),
    /// The test-only fault injection is set wrong (debug builds).
    #[error("{0}")]
    FaultInjection(String),
    /// The servo thread panicked; the stream has stopped.
    #[error(
        "the servo thread panicked: {0}; the stream stopped, exiting so that the node can be restarted"
    )]
    ServoPanic(String),
    /// The DDS side could not be set up.
    #[error("DDS setup ({what}): {message}")]
    Dds {
        /// What was being created.
        what: &'static str,
        /// The middleware's message.
        message: String,
    },
}

fn dds<E: std::fmt::Display>(what: &'static str) -> impl FnOnce(E) -> NodeError {
    move |e| NodeError::Dds {
        what,
        message: e.to_string(),
    }
}

/// A request to end the node, from a signal handler's thread or anywhere else.
#[derive(Default)]
pub struct Shutdown {
    requested: AtomicBool,
    waker: Mutex<Option<Arc<Waker>>>,
}

impl Shutdown {
    /// A fresh handle.
    pub fn new() -> Arc<Shutdown> {
        Arc::new(Shutdown::default())
    }

    /// Ask the node to end; it does within a few milliseconds.
    pub fn request(&self) {
        self.requested.store(true, Ordering::SeqCst);
        if let Some(w) = self.lock().as_ref() {
            // If waking fails the poll still times out within one diagnostics period.
            let _ = w.wake();
        }
    }

    /// Whether [`Self::request`] was called.
    pub(crate) fn is_requested(&self) -> bool {
        self.requested.load(Ordering::SeqCst)
    }

    fn attach(&self, waker: Arc<Waker>) {
        *self.lock() = Some(waker);
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Option<Arc<Waker>>> {
        self.waker.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// Log to the terminal (stderr, as ROS 2 does) and to `/rosout`. Not for the servo thread.
pub(crate) struct Log {
    handle: Option<NodeLoggingHandle>,
    /// The node's name (its logger's name on `/rosout`).
    name: String,
    /// Lines below this level are dropped, on both sides (`--ros-args --log-level`).
    level: LogLevel,
}

impl Log {
    fn new(node: &Node, name: &str, level: LogLevel) -> Log {
        Log {
            handle: Some(node.logging_handle()),
            name: name.to_string(),
            level,
        }
    }

    fn write(&self, level: LogLevel, tag: &str, msg: &str) {
        if (level as u8) < (self.level as u8) {
            return;
        }
        let now = Time::now();
        let ns = now.to_nanos();
        eprintln!(
            "[{tag}] [{}.{:09}] [{}]: {msg}",
            ns.div_euclid(1_000_000_000),
            ns.rem_euclid(1_000_000_000),
            self.name
        );
        if let Some(h) = &self.handle {
            h.rosout_raw(now, level, &self.name, msg, file!(), "", line!());
        }
    }

    /// Detail for whoever asked for `--log-level debug`.
    pub(crate) fn debug(&self, msg: &str) {
        self.write(LogLevel::Debug, "DEBUG", msg);
    }

    /// Informational.
    pub(crate) fn info(&self, msg: &str) {
        self.write(LogLevel::Info, "INFO", msg);
    }

    /// Something is off but the node carries on.
    pub(crate) fn warn(&self, msg: &str) {
        self.write(LogLevel::Warn, "WARN", msg);
    }

    /// Something failed.
    pub(crate) fn error(&self, msg: &str) {
        self.write(LogLevel::Error, "ERROR", msg);
    }
}

/// The node's name and namespace and the remaps of its topics and services, as ROS command lines
/// give them (`--ros-args -r __ns:=/robot1 -r __node:=NAME -r
/// joint_trajectory:=/arm/joint_trajectory`).
#[derive(Debug, Clone, PartialEq)]
pub struct RosNames {
    /// Absolute: `/`, or `/robot1`.
    pub namespace: String,
    /// The node's base name.
    pub node: String,
    /// `(from, to)`, relative names taken in the namespace (`~/x` in the node's own), in order:
    /// the first that matches a name wins.
    pub remaps: Vec<(String, String)>,
}

impl Default for RosNames {
    fn default() -> RosNames {
        RosNames {
            namespace: "/".into(),
            node: NODE_NAME.into(),
            remaps: Vec::new(),
        }
    }
}

impl RosNames {
    /// The node's fully qualified name, e.g. `/robot1/re_gait`.
    pub fn node_fqn(&self) -> String {
        self.absolute(&self.node)
    }

    /// `name` made absolute: as is with a leading slash, in the node's own namespace with `~/`,
    /// else in the namespace.
    fn absolute(&self, name: &str) -> String {
        if name.starts_with('/') {
            name.to_string()
        } else if let Some(rest) = name.strip_prefix("~/") {
            format!("{}/{rest}", self.node_fqn())
        } else if self.namespace == "/" {
            format!("/{name}")
        } else {
            format!("{}/{name}", self.namespace)
        }
    }

    /// The absolute name of the node's topic or service `base` after the remaps.
    pub fn resolve(&self, base: &str) -> String {
        let full = self.absolute(base);
        self.remaps
            .iter()
            .find(|(from, _)| self.absolute(from) == full)
            .map_or(full, |(_, to)| self.absolute(to))
    }

    /// A ros2-client name for `base`, resolved; an error names it.
    fn name(&self, base: &str) -> Result<Name, NodeError> {
        let full = self.resolve(base);
        Name::parse(&full).map_err(|e| NodeError::Dds {
            what: "a name",
            message: format!("`{full}` (for {base}): {e:?}"),
        })
    }
}

/// Everything the node is started with.
pub struct NodeSetup {
    /// Validated parameters.
    pub params: NodeParams,
    /// DDS domain.
    pub domain_id: u16,
    /// Service mapping, resolved.
    pub mapping: Mapping,
    /// What to stream; starts standing.
    pub walker: Walker,
    /// What answers `/optimize_gait`.
    pub optimiser: Box<dyn GaitOptimiser>,
    /// When to stop.
    pub shutdown: Arc<Shutdown>,
    /// Warnings from startup to put on rosout once it exists (e.g. ignored `--ros-args`).
    pub notes: Vec<String>,
    /// Its name, namespace and remaps.
    pub names: RosNames,
    /// Tick on `/clock` (the `use_sim_time` parameter).
    pub use_sim_time: bool,
    /// The safe crouch a fall streams (`node.fall.response: crouch`), in URDF joint order;
    /// `None`: the stand.
    pub crouch: Option<Vec<f64>>,
    /// The stabiliser (`None`: open loop always, `node.stabiliser.enabled` false).
    pub stabiliser: Option<crate::gait::stabilise::Stabiliser>,
    /// A gait like the ones the node will stream (e.g. the optimiser's starting one), to time a
    /// walking tick before the stream starts; `None`: no check.
    pub timing_gait: Option<Arc<GaitPlan>>,
    /// The parameters to serve as ROS 2 parameters (the params tree, its run-time sections
    /// settable); `None`: ros2-client's own parameter services (`use_sim_time` only).
    pub parameters: Option<SharedParams>,
    /// The lowest level logged, to the terminal and to `/rosout` (default [`LogLevel::Info`]).
    pub log_level: LogLevel,
}

/// Refuse a servo rate and look-ahead whose walking tick takes more than
/// [`servo::TICK_BUDGET_SHARE`] of the period to sample here (timed with `gait`).
fn check_tick_budget(
    walker: &Walker,
    gait: &Arc<GaitPlan>,
    params: &NodeParams,
) -> Result<Option<Duration>, NodeError> {
    let period = 1.0 / params.servo_rate_hz;
    let points = params.lookahead_points as usize;
    let Some(took) = servo::walking_tick_time(walker, gait, points, period) else {
        return Ok(None);
    };
    let budget = servo::TICK_BUDGET_SHARE * period;
    let span = crate::gait::walker::TickSamples::span(points);
    let per_point = took.as_secs_f64() / span as f64;
    if took.as_secs_f64() > budget {
        let fit = ((budget / per_point).floor() as i64 - (span - points) as i64).max(0);
        return Err(NodeError::TickBudget(format!(
            "node.servo_rate_hz = {} with node.lookahead_points = {points}: a walking tick takes \
             {:.3} ms to sample on this machine ({:.1} us a point), over {:.0} % of the {:.3} ms \
             period; lower the rate or use at most {fit} look-ahead points at this rate",
            params.servo_rate_hz,
            took.as_secs_f64() * 1e3,
            per_point * 1e6,
            servo::TICK_BUDGET_SHARE * 100.0,
            period * 1e3,
        )));
    }
    Ok(Some(took))
}

/// Largest serialized `/optimize_gait` answer (CDR with its 4-byte encapsulation header) the node
/// sends, bytes: one unfragmented DATA on any path with an MTU of 1,328 bytes or more (RustDDS
/// leaves 80 bytes of each datagram's budget, MTU - 48, for the submessage and a heartbeat). A
/// fragmented answer is lost: RustDDS 0.15.1 writes the inline QoS of DATA_FRAG submessages one
/// byte off, which Fast DDS drops (and its own debug build asserts on). The 23-joint robot's
/// answer takes about 1,115 bytes without its message.
pub const ANSWER_BUDGET: usize = 1200;

/// Shorten `resp.message` (with an ellipsis) so the answer fits [`ANSWER_BUDGET`]; the whole
/// message when it was shortened, for the log. An answer that does not fit even without its
/// message (a robot with many joints) is left as it is.
pub fn fit_one_datagram(resp: &mut OptimizeGaitResponse) -> Option<String> {
    let size = |r: &OptimizeGaitResponse| {
        let mut buf = Vec::with_capacity(2 * ANSWER_BUDGET);
        ros2_client::dds::rustdds::cdr_encoding::to_writer::<_, byteorder::LittleEndian, _>(
            &mut buf, r,
        )
        .map_or(usize::MAX, |()| buf.len() + 4)
    };
    let over = size(resp).saturating_sub(ANSWER_BUDGET);
    if over == 0 {
        return None;
    }
    const MORE: &str = "...";
    let full = resp.message.clone();
    let keep = full.len().saturating_sub(over + MORE.len());
    let mut cut = keep;
    while !full.is_char_boundary(cut) {
        cut -= 1;
    }
    resp.message = if cut == 0 {
        String::new()
    } else {
        format!("{}{MORE}", &full[..cut])
    };
    Some(full)
}

/// The ros2-client mapping for ours.
pub fn ros_mapping(m: Mapping) -> ServiceMapping {
    match m {
        Mapping::Enhanced => ServiceMapping::Enhanced,
        Mapping::Cyclone => ServiceMapping::Cyclone,
    }
}

/// QoS of the streams: reliable (a reliable subscriber such as joint_trajectory_controller
/// matches only a reliable writer) or best-effort (`reliable` false: no reader can stall it; see
/// [`crate::app::params::StreamReliability`]), keep-last, transient-local, and never blocking
/// the writer.
///
/// Transient-local, not volatile, because of how RustDDS 0.15.1 meets a reader that joins a
/// volatile writer: it marks every sequence number the writer has ever published as a pending
/// GAP for that reader, one set entry each (`RtpsReaderProxy::set_pending_gap_up_to`), built on
/// the DDS thread when the reader is discovered and, for a best-effort reader that never
/// acknowledges, kept as long as the reader stays. At 1 kHz that is 3.6 million entries an hour
/// of uptime per topic and subscriber: memory that grows with uptime and a DDS thread busy for
/// longer each time someone subscribes. A transient-local writer skips it. Volatile readers
/// (rclpy's and joint_trajectory_controller's default) match it and get no old samples.
pub fn stream_qos(reliable: bool) -> QosProfile {
    let q = QosProfile::publisher_default();
    let q = if reliable {
        q.reliability_reliable(WhenFull::Fail)
    } else {
        q.reliability_best_effort()
    };
    q.durability(Durability::TransientLocal)
        .history(History::KeepLast {
            depth: STREAM_DEPTH,
        })
}

/// Serialized size of one `/joint_trajectory` message for joints named `names` with `points`
/// points, as the servo loop fills it, bytes (its CDR encoding and encapsulation header).
pub(crate) fn trajectory_bytes(names: &[String], points: usize) -> usize {
    let point = crate::msgs::JointTrajectoryPoint {
        positions: vec![0.0; names.len()],
        velocities: vec![0.0; names.len()],
        accelerations: vec![0.0; names.len()],
        ..Default::default()
    };
    let msg = JointTrajectory {
        joint_names: names.to_vec(),
        points: vec![point; points],
        ..Default::default()
    };
    let mut buf = Vec::new();
    match ros2_client::dds::rustdds::cdr_encoding::to_writer::<_, byteorder::LittleEndian, _>(
        &mut buf, &msg,
    ) {
        Ok(()) => buf.len() + 4,
        Err(_) => 0,
    }
}

/// A reliable writer retaining this much or more is warned about, bytes.
const RETAINED_WARN_BYTES: f64 = 64.0 * 1024.0 * 1024.0;

/// Say how the streams are offered, and warn when a stopped reliable reader could stall them,
/// or when what a reliable writer may hold for its readers is large. RustDDS 0.15.1 keeps every
/// sample of a reliable transient-local writer that no matched reliable reader has acknowledged,
/// up to its window, also while no reader is matched at all; it cleans acknowledged ones every
/// few seconds. So a node nobody reliable listens to holds a window of messages (measured at 100
/// Hz with 4 look-ahead points: RSS from 21 MB to 60 MB, flat from 82 s, with RustDDS's default
/// window of 8192; 35 MB, flat from 40 s, with the lease's worth, 3000, that
/// [`stream_policies`] sets).
fn log_reliability(log: &Log, choice: StreamReliability, rate: f64, message_bytes: usize) {
    let window = StreamReliability::window(rate);
    let window_s = window as f64 / rate;
    let reliable = choice.reliable_at(rate);
    let how = if reliable { "reliable" } else { "best-effort" };
    let msg = format!(
        "/joint_trajectory and /zmp are {how} (node.stream_reliability {}): a reliable \
         writer's window of {window} samples lasts {window_s:.1} s at {rate} Hz",
        choice.name(),
    );
    if reliable && window_s < StreamReliability::LEASE_S {
        log.warn(&format!(
            "{msg}, less than a {} s participant lease: a reliable reader that stops \
             acknowledging without leaving stalls the stream for everyone from then until its \
             lease ends (use best_effort or auto)",
            StreamReliability::LEASE_S
        ));
    } else if !reliable {
        log.info(&format!(
            "{msg}: best-effort so that no reader can stall it; reliable subscribers (e.g. \
             joint_trajectory_controller's default) do not match"
        ));
    } else {
        log.info(&msg);
    }
    let held = window as f64 * message_bytes as f64;
    if reliable && held >= RETAINED_WARN_BYTES {
        log.warn(&format!(
            "/joint_trajectory messages are {message_bytes} bytes: while no reliable reader \
             acknowledges them the writer keeps up to {window} of them, {:.0} MB or more \
             (fewer node.lookahead_points, or node.stream_reliability best_effort, hold less)",
            held / 1e6
        ));
    }
}

/// Keep-last depth of the streams' writers.
pub(crate) const STREAM_DEPTH: usize = 10;

/// A sensor reader on `topic` (resolved like every name): best-effort (the ROS 2 sensor-data
/// convention, which matches any writer), keep-last 10, volatile.
fn sensor_subscription<M: RosMessage + serde::de::DeserializeOwned + 'static>(
    node: &mut Node,
    names: &RosNames,
    topic: &str,
) -> Result<ros2_client::Subscription<M>, NodeError> {
    let qos = QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    let ty = M::DEFINITION;
    let t = node
        .create_topic(
            &names.name(topic)?,
            MessageTypeName::new(ty.package, ty.name),
            &qos,
        )
        .map_err(dds("a topic"))?;
    node.create_subscription::<M>(&t, Some(qos))
        .map_err(dds("a subscription"))
}

/// Keep-last depth of the `/clock` reader: a burst of readings waits for the feed.
const CLOCK_DEPTH: usize = 100;

/// The `/clock` reader: best-effort (rclcpp's clock QoS), so that it matches a simulator's
/// writer whether that is reliable or best-effort; keep-last [`CLOCK_DEPTH`], volatile.
fn clock_subscription(
    node: &mut Node,
    names: &RosNames,
) -> Result<ros2_client::Subscription<Clock>, NodeError> {
    let qos = QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: CLOCK_DEPTH });
    let ty = Clock::DEFINITION;
    let t = node
        .create_topic(
            &names.name("clock")?,
            MessageTypeName::new(ty.package, ty.name),
            &qos,
        )
        .map_err(dds("a topic"))?;
    node.create_subscription::<Clock>(&t, Some(qos))
        .map_err(dds("a subscription"))
}

/// QoS of the services (the rmw default: reliable, volatile, keep-last 10).
pub fn service_qos() -> QosProfile {
    QosProfile::publisher_default()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// A ROS 2 name in the root namespace.
pub fn root_name(base: &str) -> Result<Name, NodeError> {
    Name::new("/", base).map_err(dds("a name"))
}

/// The DDS QoS of a stream's topic and writer: [`stream_qos`] with a resource limit of `window`
/// samples, which ros2-client's [`QosProfile`] cannot express. RustDDS bounds both a reliable
/// writer's send window and what its cache keeps by it (see [`StreamReliability::window`]).
pub(crate) fn stream_policies(reliable: bool, window: usize) -> QosPolicies {
    let window = i32::try_from(window).unwrap_or(i32::MAX);
    QosPolicies::from(&stream_qos(reliable)).modify_by(
        &QosPolicyBuilder::new()
            .resource_limits(policy::ResourceLimits {
                max_samples: window,
                max_instances: 1,
                max_samples_per_instance: window,
            })
            .build(),
    )
}

/// A publisher of `M` (or of a wrapper `T` that serialises as `M`) on `/topic`, publishing at
/// about `rate_hz` (which sizes its window, [`StreamReliability::window`]). Its topic is made
/// on the DDS participant itself, so that it carries the resource limit; the writer takes the
/// topic's QoS and is registered with the node as ros2-client's own are.
fn publisher<M: RosMessage, T: serde::Serialize>(
    ctx: &Context,
    node: &mut Node,
    node_name: &NodeName,
    names: &RosNames,
    topic: &str,
    reliable: bool,
    rate_hz: f64,
) -> Result<Publisher<T>, NodeError> {
    let ty = M::DEFINITION;
    let t = ctx
        .domain_participant()
        .create_topic(
            names.name(topic)?.to_dds_name("rt", node_name, ""),
            MessageTypeName::new(ty.package, ty.name).dds_msg_type(),
            &stream_policies(reliable, StreamReliability::window(rate_hz)),
            TopicKind::NoKey,
        )
        .map_err(dds("a topic"))?;
    node.create_publisher::<T>(&t, None)
        .map_err(dds("a publisher"))
}

fn server<S: RosService>(
    node: &mut Node,
    names: &RosNames,
    name: &str,
    mapping: Mapping,
) -> Result<Server<S::Request, S::Response>, NodeError>
where
    S::Request: ros2_client::Message + Clone + 'static,
    S::Response: ros2_client::Message + 'static,
{
    let ty = S::DEFINITION;
    node.create_server::<S::Request, S::Response>(
        ros_mapping(mapping),
        &names.name(name)?,
        &ServiceTypeName::new(ty.package, ty.name),
        service_qos(),
        service_qos(),
    )
    .map_err(dds("a service server"))
}

/// Run the node until `setup.shutdown` is requested.
pub fn run(setup: NodeSetup) -> Result<(), NodeError> {
    let inject = servo::Injection::from_env().map_err(NodeError::FaultInjection)?;
    let tick_time = match &setup.timing_gait {
        Some(g) => check_tick_budget(&setup.walker, g, &setup.params)?,
        None => None,
    };
    let ctx = Context::with_options(ContextOptions::new().domain_id(setup.domain_id))
        .map_err(dds("the DDS participant"))?;
    let names = &setup.names;
    let node_name = NodeName::new(&names.namespace, &names.node).map_err(|e| NodeError::Dds {
        what: "the node name",
        message: format!(
            "namespace `{}`, name `{}`: {e:?}",
            names.namespace, names.node
        ),
    })?;
    let options = NodeOptions::new()
        .enable_rosout(true)
        .start_parameter_services(setup.parameters.is_none());
    let mut node = ctx
        .new_node(node_name.clone(), options)
        .map_err(dds("the node"))?;
    let log = Log::new(&node, &names.node, setup.log_level);
    let param_log = Log::new(&node, &names.node, setup.log_level);
    let param_srv = setup
        .parameters
        .clone()
        .map(|p| parameters::Services::new(&mut node, &ctx, names, setup.mapping, p, param_log))
        .transpose()?;
    let rate = setup.params.servo_rate_hz;
    let reliable = setup.params.stream_reliability.reliable_at(rate);
    let traj = publisher::<JointTrajectory, Shared<JointTrajectory>>(
        &ctx,
        &mut node,
        &node_name,
        names,
        "joint_trajectory",
        reliable,
        rate,
    )?;
    let zmp = publisher::<ZmpState, Shared<ZmpState>>(
        &ctx, &mut node, &node_name, names, "zmp", reliable, rate,
    )?;
    // Once a period, and at once on a fall.
    let diag = publisher::<DiagnosticArray, DiagnosticArray>(
        &ctx,
        &mut node,
        &node_name,
        names,
        "diagnostics",
        true,
        1.0 / setup.params.diagnostics_period_s,
    )?;
    // Before the spinner, whose own `/clock` reader then shares this topic's type.
    let clock_sub = match setup.use_sim_time {
        true => Some(clock_subscription(&mut node, names)?),
        false => None,
    };
    let mut walk_srv = server::<SetBool>(&mut node, names, "walk", setup.mapping)?;
    let mut opt_srv = server::<OptimizeGait>(&mut node, names, "optimize_gait", setup.mapping)?;
    let mut poll = Poll::new().map_err(dds("the poll"))?;
    let waker = Arc::new(Waker::new(poll.registry(), WAKE).map_err(dds("the waker"))?);
    let mut goals =
        action::GoalServer::create(&mut node, names, setup.mapping, Arc::clone(&waker))?;
    let mut reset_srv = server::<Trigger>(&mut node, names, "reset", setup.mapping)?;
    let imu_sub = match setup.params.imu_topic.as_str() {
        "" => None,
        topic => Some(sensor_subscription::<Imu>(&mut node, names, topic)?),
    };
    // The feet's wrenches are read only for the ankle compliance and the touchdown timing:
    // while both are off they would cost the node a reader and a thread each for nothing.
    let cop = &setup.params.stabiliser.cop;
    let compliance = setup.stabiliser.is_some()
        && (cop.roll_gain_rad_s_per_m > 0.0 || cop.pitch_gain_rad_s_per_m > 0.0)
        || setup.params.touchdown.enabled;
    let mut foot_subs = Vec::new();
    for (side, topic) in [
        (Side::Left, &setup.params.left_foot_wrench_topic),
        (Side::Right, &setup.params.right_foot_wrench_topic),
    ] {
        if compliance && !topic.is_empty() {
            let sub = sensor_subscription::<WrenchStamped>(&mut node, names, topic)?;
            foot_subs.push((side, sub, Arc::new(feet::FootSlot::default())));
        }
    }
    let spinner = node.spinner().map_err(dds("the spinner"))?;
    std::thread::Builder::new()
        .name("re_gait spinner".into())
        .spawn(move || {
            // It ends with an error only if its readers cannot be made; the node still streams.
            let _ = exec::block_on(spinner.spin());
        })
        .map_err(dds("the spinner thread"))?;
    let param_thread = param_srv.map(parameters::Services::spawn).transpose()?;

    setup.shutdown.attach(Arc::clone(&waker));
    let reg = poll.registry();
    reg.register(&mut walk_srv, WALK, Interest::READABLE)
        .map_err(dds("polling /walk"))?;
    reg.register(&mut opt_srv, OPTIMIZE, Interest::READABLE)
        .map_err(dds("polling /optimize_gait"))?;
    goals.register(reg)?;
    reg.register(&mut reset_srv, RESET, Interest::READABLE)
        .map_err(dds("polling /reset"))?;
    let mut worker = services::Worker::spawn(setup.optimiser, Arc::clone(&waker))
        .map_err(dds("the optimiser thread"))?;

    let robot = Arc::clone(setup.walker.robot());
    let crouch = setup
        .crouch
        .clone()
        .unwrap_or_else(|| setup.walker.stand().q.clone());
    let imu_slot = Arc::new(fall::ImuSlot::default());
    let (recorder, servo_tap, diag_tap) = recording::start(&setup.params, reliable)?;
    let (commands, command_rx) = mpsc::channel();
    let stats = Arc::new(ServoStats::default());
    let servo = servo::Servo {
        walker: setup.walker,
        rate_hz: setup.params.servo_rate_hz,
        use_sim_time: setup.use_sim_time,
        priority: setup.params.servo_priority,
        lookahead_points: setup.params.lookahead_points as usize,
        joint_names: robot.joint_names(),
        limits: robot.joints().iter().map(|j| j.limits).collect(),
        trajectory: traj,
        zmp,
        stats: Arc::clone(&stats),
        commands: command_rx,
        record: servo_tap,
        inject,
        fall: fall::FallWatch::new(
            FallLimits {
                tilt_rad: setup.params.fall.tilt_rad,
                rate_rad_s: setup.params.fall.rate_rad_s,
                upright_rad: setup.params.fall.upright_rad,
            },
            fall::ImuLimits {
                timeout_s: setup.params.imu_timeout_s,
                max_rate_rad_s: setup.params.imu_max_rate_rad_s,
                recover_s: setup.params.imu_recover_s,
            },
            setup.params.fall.response,
            crouch,
            imu_sub.as_ref().map(|_| Arc::clone(&imu_slot)),
        ),
        feet: feet::FeetWatch::new(
            Side::BOTH.map(|side| {
                foot_subs
                    .iter()
                    .find(|(s, _, _)| *s == side)
                    .map(|(_, _, slot)| Arc::clone(slot))
            }),
            setup.params.imu_timeout_s,
            setup.params.stabiliser.cop.min_force_n,
        ),
        stabiliser: setup.stabiliser,
        touchdown: (setup.params.touchdown.enabled && !foot_subs.is_empty())
            .then(|| crate::gait::touchdown::Touchdown::new(setup.params.touchdown.settings())),
        on_fall: {
            let w = Arc::clone(&waker);
            Box::new(move || {
                let _ = w.wake();
            })
        },
        // The node's thread learns at once that the loop has ended (it polls for the panic).
        on_exit: Box::new(move |_| {
            let _ = waker.wake();
        }),
    }
    .spawn()
    .map_err(dds("the servo thread"))?;
    let (servo, realtime) = servo;
    let imu_feed = match imu_sub {
        Some(sub) => {
            Some(fall::feed(sub, imu_slot, Arc::clone(&stats)).map_err(dds("the IMU thread"))?)
        }
        None => None,
    };
    let mut foot_feeds = Vec::new();
    for (side, sub, slot) in foot_subs {
        foot_feeds.push(
            feet::feed(side, sub, slot, Arc::clone(&stats)).map_err(dds("a foot wrench thread"))?,
        );
    }
    let clock_feed = match clock_sub {
        Some(sub) => Some(
            clock::feed(sub, commands.clone(), Arc::clone(&stats))
                .map_err(dds("the clock thread"))?,
        ),
        None => None,
    };
    log.info(&format!(
        "streaming {} joints of {} at {} Hz ({} points per message) on ROS_DOMAIN_ID {}, \
         service mapping {}",
        robot.dof(),
        robot.name(),
        setup.params.servo_rate_hz,
        setup.params.lookahead_points,
        setup.domain_id,
        setup.mapping.name()
    ));
    for n in &setup.notes {
        log.warn(n);
    }
    if setup.use_sim_time {
        log.info(&format!(
            "use_sim_time: the servo loop ticks on {} (one tick per {:.3} ms of simulated time); \
             nothing is streamed until it comes",
            names.resolve("clock"),
            1e3 / rate
        ));
    }
    log_reliability(
        &log,
        setup.params.stream_reliability,
        rate,
        trajectory_bytes(&robot.joint_names(), setup.params.lookahead_points as usize),
    );
    if let Some(r) = &recorder {
        log.info(&format!(
            "recording /joint_trajectory, /zmp and /diagnostics to {} ({} chunks of {} KiB)",
            r.dir.display(),
            setup.params.record_compression.name(),
            setup.params.record_chunk_kib
        ));
    }
    if let Some(took) = tick_time {
        log.info(&format!(
            "a walking tick samples in {:.3} ms here, {:.0} % of the period",
            took.as_secs_f64() * 1e3,
            took.as_secs_f64() * setup.params.servo_rate_hz * 100.0
        ));
    }
    if let Err(e) = &realtime {
        log.warn(&format!(
            "servo thread at normal priority ({e}); set node.servo_priority: 0 to silence this"
        ));
    }

    let mut shell = Shell {
        walk_srv,
        reset_srv,
        falls_seen: 0,
        opt_srv,
        goals,
        diag,
        commands,
        log,
        diag_ctx: diagnostics::Context {
            rate_hz: setup.params.servo_rate_hz,
            optimising: false,
            last_cost: None,
            hardware_id: robot.name().to_string(),
            realtime: realtime.is_ok() && setup.params.servo_priority > 0,
            sim_time: setup.use_sim_time,
            stabiliser: setup.params.stabiliser.enabled,
            touchdown: setup.params.touchdown.enabled
                && !(setup.params.left_foot_wrench_topic.is_empty()
                    && setup.params.right_foot_wrench_topic.is_empty()),
        },
        prev: diagnostics::Snapshot::take(&stats),
        stats,
        record: diag_tap,
        recording: recorder.as_ref().map(recording::Watch::new),
    };
    let period = Duration::from_secs_f64(setup.params.diagnostics_period_s);
    let mut next_diag = Instant::now() + period;
    let mut events = Events::with_capacity(16);
    let mut panicked = None;
    while !setup.shutdown.is_requested() {
        if let Some(p) = shell.stats.panicked() {
            panicked = Some(p);
            break;
        }
        let timeout = next_diag.saturating_duration_since(Instant::now());
        if let Err(e) = poll.poll(&mut events, Some(timeout))
            && e.kind() != std::io::ErrorKind::Interrupted
        {
            shell.log.warn(&format!("poll failed: {e}"));
            std::thread::sleep(Duration::from_millis(10));
        }
        for ev in events.iter() {
            match ev.token() {
                WALK => shell.serve_walk(),
                RESET => shell.serve_reset(),
                OPTIMIZE => shell.serve_optimize(&mut worker),
                action::GOAL => {
                    let stops = shell.stats.stops.load(Ordering::Relaxed);
                    shell.goals.serve_goals(&mut worker, stops, &shell.log);
                }
                action::CANCEL => shell.goals.serve_cancels(&shell.log),
                action::RESULT => shell.goals.serve_results(&shell.log),
                _ => {}
            }
        }
        shell.goals.pump_feedback();
        shell.finish_optimisations(&mut worker);
        let now = Instant::now();
        // A fall is reported at once, not at the next period.
        let fell = shell.new_fall();
        if now >= next_diag || fell {
            shell.publish_diagnostics(worker.busy());
            next_diag = (next_diag + period).max(now);
        }
    }
    if let Some(p) = &panicked {
        shell.log.error(&format!(
            "the servo thread panicked: {p}; the stream has stopped, exiting"
        ));
        shell.publish_diagnostics(worker.busy());
        // Let the ERROR reach /rosout's and /diagnostics' readers before the process goes.
        std::thread::sleep(Duration::from_millis(200));
    } else {
        shell.log.info("shutting down");
        shell.stop_for_shutdown(Duration::from_secs_f64(setup.params.shutdown_timeout_s));
        // A panic during the stop still ends in a non-zero exit.
        panicked = shell.stats.panicked();
        if let Some(p) = &panicked {
            shell
                .log
                .error(&format!("the servo thread panicked while stopping: {p}"));
        }
    }
    let Shell {
        commands,
        log,
        record,
        ..
    } = shell;
    // The feed holds a sender too: it goes first, so the loop sees the channel close.
    if let Some(f) = clock_feed {
        f.stop();
    }
    if let Some(f) = imu_feed {
        f.stop();
    }
    for f in foot_feeds {
        f.stop();
    }
    drop(commands);
    drop(record);
    if let Some(t) = param_thread {
        t.stop();
    }
    // The loop sees the closed channel at once; it ends within one tick.
    let _ = servo.join();
    // Every tap is gone now (the servo's with its thread, the shell's with the shell): the
    // recorder writes its last chunk, the summary and metadata.yaml.
    if let Some(r) = recorder {
        let dropped = r.stats.dropped.load(Ordering::Relaxed);
        let dir = r.dir.clone();
        match r.finish() {
            Ok(info) => log.info(&format!(
                "bag {} closed: {} messages recorded, {dropped} dropped",
                dir.display(),
                info.message_count
            )),
            Err(e) => log.warn(&format!("bag {}: {e}", dir.display())),
        }
    }
    match panicked {
        Some(p) => Err(NodeError::ServoPanic(p)),
        None => Ok(()),
    }
}

/// The node-thread side: servers, diagnostics, and the line to the servo loop.
struct Shell {
    walk_srv: Server<SetBoolRequest, SetBoolResponse>,
    reset_srv: Server<TriggerRequest, TriggerResponse>,
    /// Falls reported so far.
    falls_seen: u64,
    opt_srv: Server<OptimizeGaitRequest, OptimizeGaitResponse>,
    goals: action::GoalServer,
    diag: Publisher<DiagnosticArray>,
    commands: Sender<ServoCommand>,
    log: Log,
    diag_ctx: diagnostics::Context,
    prev: diagnostics::Snapshot,
    stats: Arc<ServoStats>,
    record: Option<crate::bag::Tap>,
    recording: Option<recording::Watch>,
}

/// The next request waiting at a server. One that cannot be read is logged and dropped, and the
/// next one is read, so a malformed request stalls none behind it; `None` when none is waiting,
/// or once `malformed` (counted over one wake-up) exceeds [`MALFORMED_PER_WAKE`].
fn next_request<T, E: std::fmt::Display>(
    log: &Log,
    service: &str,
    mut receive: impl FnMut() -> Result<Option<T>, E>,
    malformed: &mut u32,
) -> Option<T> {
    loop {
        match receive() {
            Ok(request) => return request,
            Err(e) => {
                log.warn(&format!("{service}: a malformed request dropped: {e}"));
                *malformed += 1;
                if *malformed > MALFORMED_PER_WAKE {
                    return None;
                }
            }
        }
    }
}

/// Ticks of the stand streamed after a controlled stop before the stream ends (at most 0.1 s of
/// them).
const STAND_TICKS_AT_EXIT: f64 = 10.0;

impl Shell {
    /// The controlled end of a walk: stop as `/walk false` does, wait for the stand (and for the
    /// guard to finish any return to it), stream it a few ticks, all within `budget`. Standing
    /// already, it returns at once.
    fn stop_for_shutdown(&mut self, budget: Duration) {
        let st = Arc::clone(&self.stats);
        let settled = || st.state() == WalkState::Standing && !st.holding.load(Ordering::Relaxed);
        if settled() {
            return;
        }
        let until = Instant::now() + budget;
        let resp = services::walk(&self.commands, false);
        self.log.info(&format!(
            "shutdown while {}: stopping first ({})",
            st.state().name(),
            resp.message
        ));
        while !settled() && Instant::now() < until && st.panicked().is_none() {
            std::thread::sleep(Duration::from_millis(5));
        }
        if !settled() {
            self.log.warn(&format!(
                "shutdown: not standing after {:.1} s (node.shutdown_timeout_s); the stream \
                 ends where the walk is",
                budget.as_secs_f64()
            ));
            return;
        }
        let rate = self.diag_ctx.rate_hz;
        let ticks = STAND_TICKS_AT_EXIT.min((0.1 * rate).ceil()).max(1.0) as u64;
        let stood = st.ticks.load(Ordering::Relaxed);
        while st.ticks.load(Ordering::Relaxed) < stood + ticks && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(2));
        }
        self.log.info("shutdown: standing");
    }

    fn serve_walk(&mut self) {
        let mut malformed = 0;
        while let Some((id, req)) = next_request(
            &self.log,
            "/walk",
            || self.walk_srv.receive_request(),
            &mut malformed,
        ) {
            let resp = services::walk(&self.commands, req.data);
            self.log.info(&format!(
                "/walk {}: {} ({})",
                req.data,
                if resp.success { "accepted" } else { "refused" },
                resp.message
            ));
            if let Err(e) = self.walk_srv.send_response(id, resp) {
                self.log
                    .warn(&format!("/walk: cannot send the answer: {e}"));
            }
        }
    }

    fn serve_reset(&mut self) {
        let mut malformed = 0;
        while let Some((id, _)) = next_request(
            &self.log,
            "/reset",
            || self.reset_srv.receive_request(),
            &mut malformed,
        ) {
            let resp = fall::reset(&self.commands);
            self.log.info(&format!(
                "/reset: {} ({})",
                if resp.success { "accepted" } else { "refused" },
                resp.message
            ));
            if let Err(e) = self.reset_srv.send_response(id, resp) {
                self.log
                    .warn(&format!("/reset: cannot send the answer: {e}"));
            }
        }
    }

    /// Whether the servo loop detected a fall since the last call; logs it as an ERROR.
    fn new_fall(&mut self) -> bool {
        let falls = self.stats.falls.load(Ordering::Relaxed);
        if falls == self.falls_seen {
            return false;
        }
        self.falls_seen = falls;
        let cause = self
            .stats
            .fall_cause
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone();
        self.log.error(&format!(
            "the robot fell ({cause}): walking stopped; /walk is refused until it stands and \
             /reset is called"
        ));
        true
    }

    fn serve_optimize(&mut self, worker: &mut services::Worker) {
        let mut malformed = 0;
        while let Some((id, req)) = next_request(
            &self.log,
            "/optimize_gait",
            || self.opt_srv.receive_request(),
            &mut malformed,
        ) {
            let stops = self.stats.stops.load(Ordering::Relaxed);
            match worker.submit(id, req, stops) {
                Ok(()) => self.log.info("/optimize_gait: optimising"),
                Err(why) => {
                    self.log.warn(&format!("/optimize_gait refused: {why}"));
                    self.answer_optimize(id, OptimizeGaitResponse::refused(why));
                }
            }
        }
    }

    fn finish_optimisations(&mut self, worker: &mut services::Worker) {
        while let Some(done) = worker.poll() {
            let (origin, resp) = match done.origin {
                Origin::Service(_) => (done.origin, services::finish(done, &self.commands)),
                Origin::Goal(g) => (
                    done.origin,
                    self.goals.finish(g, done, &self.commands, &self.log),
                ),
            };
            let what = match origin {
                Origin::Service(_) => "/optimize_gait".to_string(),
                Origin::Goal(g) => format!("/optimize_gait goal {g:?}"),
            };
            if resp.success {
                self.diag_ctx.last_cost = Some(resp.cost);
                self.log.info(&format!(
                    "{what}: cost {:.6} (feasible {}) in {:.2} s",
                    resp.cost, resp.feasible, resp.elapsed
                ));
            } else {
                self.log.warn(&format!("{what} failed: {}", resp.message));
            }
            if let Origin::Service(id) = origin {
                self.answer_optimize(id, resp);
            }
        }
    }

    fn answer_optimize(&mut self, id: ros2_client::RmwRequestId, mut resp: OptimizeGaitResponse) {
        if let Some(full) = fit_one_datagram(&mut resp) {
            self.log.info(&format!(
                "/optimize_gait: the answer's message, shortened to fit one datagram: {full}"
            ));
        }
        if let Err(e) = self.opt_srv.send_response(id, resp) {
            self.log
                .warn(&format!("/optimize_gait: cannot send the answer: {e}"));
        }
    }

    fn publish_diagnostics(&mut self, optimising: bool) {
        let now = diagnostics::Snapshot::take(&self.stats);
        let (was, is) = (&self.prev.faults, &now.faults);
        if is.guard_trips > was.guard_trips {
            self.log.error(&is.last);
        } else if is.restart_failures > was.restart_failures {
            self.log.warn(&is.last);
        }
        if was.holding && !is.holding {
            self.log
                .info("the stream is back at the stand after the fault; /walk is accepted again");
        }
        if now.fall.sensor_faults > self.prev.fall.sensor_faults {
            self.log.warn(&format!(
                "open loop: {}; the node streams the plan without feedback until the IMU's \
                 readings are trusted again",
                now.fall.sensor_fault
            ));
        } else if now.fall.loop_closed && !self.prev.fall.loop_closed {
            self.log.info("closed loop: the IMU's readings are trusted");
        }
        if is.expired > was.expired {
            self.log.warn(&format!(
                "{} servo commands dropped: their askers had stopped waiting",
                is.expired - was.expired
            ));
        }
        self.diag_ctx.optimising = optimising;
        let mut status = diagnostics::status(&self.prev, &now, &self.diag_ctx);
        if let Some(watch) = self.recording.as_mut() {
            let counts = watch.dropped_since();
            if counts.2 > 0 {
                self.log.warn(&format!(
                    "{} messages not recorded: the bag writer fell behind (a slow disk)",
                    counts.2
                ));
            }
            let (failure, first) = watch.failure();
            if first {
                self.log.error(failure.unwrap_or_default());
            }
            diagnostics::add_recording(&mut status, failure, counts);
        }
        self.prev = now;
        // With use_sim_time the node's time is the last /clock (0 before the first), as rclcpp's.
        let stamp = match self.diag_ctx.sim_time {
            true => Time::from_nanos(self.prev.clock.ns),
            false => Time::now(),
        };
        let msg = diagnostics::array(stamp, status);
        if let Some(tap) = self.record.as_mut() {
            let ns = msg.header.stamp.to_nanos().max(0) as u64;
            tap.record(recording::DIAGNOSTICS, ns, &msg);
        }
        // Refused only when a reader stopped acknowledging; the next period tries again.
        let _ = self.diag.publish(msg);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn answer(joints: usize, message: &str) -> OptimizeGaitResponse {
        OptimizeGaitResponse {
            success: true,
            message: message.into(),
            joint_names: (0..joints).map(|j| format!("joint_{j:02}")).collect(),
            key_poses: vec![0.1; 3 * joints],
            started_from: "cache".into(),
            ..Default::default()
        }
    }

    fn wire_size(r: &OptimizeGaitResponse) -> usize {
        let mut buf = Vec::new();
        ros2_client::dds::rustdds::cdr_encoding::to_writer::<_, byteorder::LittleEndian, _>(
            &mut buf, r,
        )
        .expect("cdr");
        buf.len() + 4
    }

    /// A long message is cut (at a character, with an ellipsis) so that the answer fits one
    /// datagram; a short one is left alone; an answer too big without its message loses the
    /// message only.
    #[test]
    fn answers_are_kept_within_one_datagram() {
        let long = "answered from the gait cache: é ".repeat(20);
        let mut a = answer(23, &long);
        assert!(wire_size(&a) > ANSWER_BUDGET);
        assert_eq!(fit_one_datagram(&mut a).as_deref(), Some(long.as_str()));
        assert!(wire_size(&a) <= ANSWER_BUDGET, "{}", wire_size(&a));
        assert!(wire_size(&a) > ANSWER_BUDGET - 8, "cut more than needed");
        assert!(a.message.ends_with("...") && long.starts_with(a.message.trim_end_matches("...")));
        let mut short = answer(23, "kept in the gait cache");
        assert_eq!(fit_one_datagram(&mut short), None);
        assert_eq!(short.message, "kept in the gait cache");
        let mut big = answer(60, "a message");
        assert!(fit_one_datagram(&mut big).is_some());
        assert_eq!(big.message, "");
        assert_eq!(big.joint_names.len(), 60);
    }

    /// A stream's DDS QoS is the profile's (reliability, transient-local, keep-last) with the
    /// window as its resource limit, which is what RustDDS sizes the writer's cache by.
    #[test]
    fn a_stream_carries_its_window_as_a_resource_limit() {
        for reliable in [true, false] {
            let p = stream_policies(reliable, 3000);
            let limits = p.resource_limits().expect("resource limits");
            assert_eq!(
                (limits.max_samples, limits.max_samples_per_instance),
                (3000, 3000)
            );
            assert_eq!(p.is_reliable(), reliable);
            assert_eq!(p.durability(), Some(policy::Durability::TransientLocal));
            assert_eq!(
                p.history(),
                Some(policy::History::KeepLast {
                    depth: STREAM_DEPTH as i32
                })
            );
        }
    }

    /// The Robo-Erectus' 23 joints: 4 look-ahead points make a message of under 3 KB, whose
    /// reliable window at 100 Hz (3000 of them) is not warned about, nor the largest (8192);
    /// 100 points make one of over 55 KB, a window of over 165 MB at 100 Hz, which is.
    #[test]
    fn a_large_reliable_window_is_told_by_the_message_size() {
        let robot =
            crate::model::Robot::from_urdf_str(include_str!("../../urdf/robo_erectus.urdf"))
                .expect("the checked-in URDF");
        let names = robot.joint_names();
        let (small, large) = (trajectory_bytes(&names, 4), trajectory_bytes(&names, 100));
        assert!(small > 4 * 3 * 8 * 23 && small < 3000, "{small}");
        assert!(large > 100 * 3 * 8 * 23 && large < 60_000, "{large}");
        let held = |b: usize| StreamReliability::window(100.0) as f64 * b as f64;
        assert!(held(small) < RETAINED_WARN_BYTES && held(large) > 165e6);
        assert!(StreamReliability::RELIABLE_WINDOW * (small as f64) < RETAINED_WARN_BYTES);
    }
}

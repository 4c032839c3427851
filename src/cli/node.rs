//! `re-gait [node] [--params FILE] [--urdf FILE] [--ros-args --params-file FILE ...]`: run the
//! ROS 2 node until SIGINT or SIGTERM.
//!
//! Everything the user can get wrong (params file, URDF, environment) is checked before anything
//! is printed, so a bad start is one line on stderr and a non-zero exit.

use super::model::load_robot;
use anyhow::{Context, Result, bail};
use re_gait::app::gait_cache::GaitCache;
use re_gait::app::params::{ParamError, Params};
use re_gait::app::problem::GaitProblem;
use re_gait::app::service::{DEFAULT_PRIORITY, GaitService};
use re_gait::exec::Priority;
use re_gait::gait::mirror::Mirror;
use re_gait::gait::stabilise::Stabiliser;
use re_gait::gait::{StandPose, Walker};
use re_gait::node::{self, GaitOptimiser, LogLevel, NodeSetup, Shutdown, config};
use re_gait::optim::Problem;
use signal_hook::consts::{SIGINT, SIGTERM};
use std::ffi::OsString;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

/// How much longer than `node.shutdown_timeout_s` the whole shutdown (the stop, then closing the
/// bag and the DDS side) may take before the process exits regardless, with status 1.
const SHUTDOWN_GRACE: Duration = Duration::from_millis(1500);

/// Options of `re-gait node`.
#[derive(clap::Args, Debug, Default)]
pub struct NodeArgs {
    /// ROS 2 params file (`re_gait: ros__parameters: ...`); default: built-in defaults.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// The robot's URDF (default: the embedded Robo-Erectus).
    #[arg(long, value_name = "FILE")]
    pub urdf: Option<PathBuf>,
    /// Record /joint_trajectory, /zmp and /diagnostics into this new rosbag2 bag directory
    /// (MCAP); overrides the parameter `node.record_dir`.
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
}

/// The optimiser's priority: [`DEFAULT_PRIORITY`], or what `RE_GAIT_OPTIMIZER_PRIORITY` names
/// (a bench's choice: `nice`, `idle`, `normal`).
fn optimiser_priority_from_env() -> Result<Priority> {
    match std::env::var(Priority::ENV) {
        Ok(v) => Priority::parse(&v).map_err(anyhow::Error::msg),
        Err(std::env::VarError::NotPresent) => Ok(DEFAULT_PRIORITY),
        Err(std::env::VarError::NotUnicode(v)) => {
            bail!("{} = {v:?}: must be idle, nice or normal", Priority::ENV)
        }
    }
}

/// What was found between `--ros-args` and `--` (or the end).
#[derive(Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `--params-file FILE`.
    pub params_files: Vec<PathBuf>,
    /// Remaps, `-r FROM:=TO` or a bare `FROM:=TO`, in order; `__ns` and `__node` (or `__name`)
    /// set the namespace and the node's name.
    pub remaps: Vec<(String, String)>,
    /// `-p NAME:=VALUE`: a parameter of the params file's tree by its dotted name
    /// (`node.servo_rate_hz:=50`), the value read as YAML.
    pub params: Vec<(String, String)>,
    /// `--log-level LEVEL` or `--log-level LOGGER:=LEVEL`, in order.
    pub log_levels: Vec<String>,
    /// Understood but not acted on (other log settings), reported as warnings.
    pub ignored: Vec<String>,
    /// Not understood; the node refuses to start with them.
    pub problems: Vec<String>,
}

/// ROS arguments that take a value and that this node does not act on.
const IGNORED_WITH_VALUE: &[&str] = &["-e", "--enclave", "--log-config-file", "--log-file-name"];

/// Split the command line into what clap parses and the `--ros-args` sections (as ROS launch
/// passes them: `re-gait --ros-args --params-file FILE -r __node:=re_gait`).
pub fn split_ros_args(args: impl IntoIterator<Item = OsString>) -> (Vec<OsString>, RosArgs) {
    let mut ours = Vec::new();
    let mut ros = RosArgs::default();
    let mut it = args.into_iter();
    while let Some(a) = it.next() {
        if a != "--ros-args" {
            ours.push(a);
            continue;
        }
        while let Some(r) = it.next() {
            let r = r.to_string_lossy().into_owned();
            match r.as_str() {
                "--" => break,
                "--ros-args" => {}
                "--log-level" => match it.next() {
                    Some(v) => ros.log_levels.push(v.to_string_lossy().into_owned()),
                    None => ros.problems.push("--log-level needs a level".into()),
                },
                "--params-file" => match it.next() {
                    Some(f) => ros.params_files.push(PathBuf::from(f)),
                    None => ros.problems.push("--params-file needs a file".into()),
                },
                flag @ ("-r" | "--remap" | "-p" | "--param") => {
                    let v = it.next().map(|v| v.to_string_lossy().into_owned());
                    match v.as_deref().and_then(|v| v.split_once(":=")) {
                        Some((from, to)) if !from.is_empty() && !to.is_empty() => {
                            let pair = (from.to_string(), to.to_string());
                            if flag == "-p" || flag == "--param" {
                                ros.params.push(pair);
                            } else {
                                ros.remaps.push(pair);
                            }
                        }
                        _ => ros
                            .problems
                            .push(format!("{flag} needs NAME:=VALUE, not {v:?}")),
                    }
                }
                flag if IGNORED_WITH_VALUE.contains(&flag) => match it.next() {
                    Some(v) => ros.ignored.push(format!("{flag} {}", v.to_string_lossy())),
                    None => ros.problems.push(format!("{flag} needs a value")),
                },
                flag if flag.starts_with("--enable-") || flag.starts_with("--disable-") => {
                    ros.ignored.push(flag.to_string())
                }
                remap if remap.contains(":=") => match remap.split_once(":=") {
                    Some((from, to)) if !from.is_empty() && !to.is_empty() => {
                        ros.remaps.push((from.to_string(), to.to_string()))
                    }
                    _ => ros.problems.push(format!("bad remap `{remap}`")),
                },
                other => ros.problems.push(format!("unknown ROS argument `{other}`")),
            }
        }
    }
    (ours, ros)
}

/// The params file to use: `--params` or one `--ros-args --params-file`.
fn params_path(args: &NodeArgs, ros: &RosArgs) -> Result<Option<PathBuf>> {
    if let Some(p) = ros.problems.first() {
        bail!("--ros-args: {p}");
    }
    let mut all: Vec<&PathBuf> = args.params.iter().collect();
    all.extend(ros.params_files.iter());
    match all.as_slice() {
        [] => Ok(None),
        [one] => Ok(Some((*one).clone())),
        _ => bail!(
            "give one params file (--params or --ros-args --params-file), not {}",
            all.len()
        ),
    }
}

/// The node's name, namespace and remaps from the `--ros-args` remaps.
fn ros_names(ros: &RosArgs) -> node::RosNames {
    let mut names = node::RosNames::default();
    for (from, to) in &ros.remaps {
        match from.as_str() {
            "__ns" if to.starts_with('/') => names.namespace = to.clone(),
            "__ns" => names.namespace = format!("/{to}"),
            "__node" | "__name" => names.node = to.clone(),
            _ => names.remaps.push((from.clone(), to.clone())),
        }
    }
    if names.namespace.len() > 1 {
        names.namespace = names.namespace.trim_end_matches('/').to_string();
    }
    names
}

/// `params` with the `-p NAME:=VALUE` overrides set, validated as a params file is; a name the
/// tree does not have, or a bad value, is refused naming it.
fn with_overrides(params: Params, overrides: &[(String, String)]) -> Result<Params> {
    if overrides.is_empty() {
        return Ok(params);
    }
    let mut changes = Vec::new();
    for (name, value) in overrides {
        let v = serde_yaml::from_str(value)
            .with_context(|| format!("-p {name}:={value}: not a YAML value"))?;
        changes.push((name.clone(), v));
    }
    params
        .with_changes(&changes, "the -p overrides")
        .map_err(|e| match &e {
            ParamError::Unknown { name } => {
                let value = overrides.iter().find(|(n, _)| n == name).map(|(_, v)| v);
                anyhow::anyhow!("-p {name}:={}: {e}", value.map_or("", String::as_str))
            }
            _ => anyhow::anyhow!("-p: {e}"),
        })
}

/// The node's lowest log level from the `--log-level` arguments: the last `LOGGER:=LEVEL` that
/// names the node's logger (its name, or its namespace and name joined with dots, as ROS 2 names
/// it), else the last bare `LEVEL`, else info. A logger of another name is not this node's: it
/// is reported in `notes`. A level that is not one of ROS 2's five is an error naming it.
fn log_level(ros: &RosArgs, names: &node::RosNames, notes: &mut Vec<String>) -> Result<LogLevel> {
    let dotted = names.node_fqn().trim_start_matches('/').replace('/', ".");
    let mut default = None;
    let mut own = None;
    for arg in &ros.log_levels {
        let (logger, level) = match arg.split_once(":=") {
            Some((logger, level)) => (Some(logger), level),
            None => (None, arg.as_str()),
        };
        let parsed = parse_level(level).with_context(|| {
            format!(
                "--ros-args --log-level {arg}: `{level}` is not a log level (debug, info, warn, \
                 error or fatal)"
            )
        })?;
        match logger {
            None => default = Some(parsed),
            Some(l) if l == names.node || l == dotted => own = Some(parsed),
            Some(l) => notes.push(format!(
                "--log-level {arg}: this node has no logger `{l}` (its logger is `{}`); ignored",
                names.node
            )),
        }
    }
    Ok(own.or(default).unwrap_or(LogLevel::Info))
}

/// One of ROS 2's log levels, in any case.
fn parse_level(text: &str) -> Option<LogLevel> {
    Some(match text.to_ascii_lowercase().as_str() {
        "debug" => LogLevel::Debug,
        "info" => LogLevel::Info,
        "warn" => LogLevel::Warn,
        "error" => LogLevel::Error,
        "fatal" => LogLevel::Fatal,
        _ => return None,
    })
}

/// Stop the node on SIGINT or SIGTERM; exit at once on a second one, and regardless if shutting
/// down takes longer than `budget` and the grace period.
fn handle_signals(shutdown: Arc<Shutdown>, budget: Duration) -> Result<()> {
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])
        .context("installing signal handlers")?;
    std::thread::Builder::new()
        .name("re_gait signals".into())
        .spawn(move || {
            let mut seen = 0;
            for _ in signals.forever() {
                seen += 1;
                if seen > 1 {
                    std::process::exit(130);
                }
                shutdown.request();
                std::thread::spawn(move || {
                    std::thread::sleep(budget + SHUTDOWN_GRACE);
                    eprintln!("re-gait: shutdown took too long; exiting now");
                    std::process::exit(1);
                });
            }
        })
        .context("starting the signal thread")?;
    Ok(())
}

/// Run the node.
pub fn run(args: NodeArgs, ros: RosArgs) -> Result<()> {
    let all = match params_path(&args, &ros)? {
        Some(p) => Params::from_file(&p)?,
        None => Params::default(),
    };
    let mut all = with_overrides(all, &ros.params)?;
    if let Some(dir) = &args.record {
        all.node.record_dir = dir.to_string_lossy().into_owned();
    }
    let params = all.node.clone();
    let names = ros_names(&ros);
    let mut notes: Vec<String> = ros
        .ignored
        .iter()
        .map(|a| format!("ignored ROS argument `{a}` (not supported by this node)"))
        .collect();
    let log_level = log_level(&ros, &names, &mut notes)?;
    let use_sim_time = all.use_sim_time;
    let shutdown = Shutdown::new();
    handle_signals(
        Arc::clone(&shutdown),
        Duration::from_secs_f64(params.shutdown_timeout_s),
    )?;
    let domain_id = config::domain_id_from_env()?;
    let priority = optimiser_priority_from_env()?;
    let mapping = params.service_mapping.resolve_from_env();
    let robot = match args.urdf.as_deref() {
        Some(path) => load_robot(Some(path))?,
        None => re_gait::app::pipeline::robot_for(&all)?,
    };
    // The walker mirrors steps left to right and stands on both soles: check the robot has what
    // its roles name.
    let roles = all.roles(&robot);
    roles.check(&robot)?;
    Mirror::new(&robot, &roles)?;
    let nominal = vec![0.0; robot.dof()];
    let stand = StandPose::compute(&robot, &roles, &nominal, all.stand.pelvis_drop_m)
        .context("standing pose")?;
    // The safe pose of a fall: the stand with the pelvis lower.
    let drop = all.stand.pelvis_drop_m + all.node.fall.crouch_drop_m;
    let crouch = StandPose::compute(&robot, &roles, &nominal, drop)
        .with_context(|| format!("the crouch (node.fall.crouch_drop_m, pelvis {drop} m down)"))?
        .q;
    let stabiliser = params
        .stabiliser
        .enabled
        .then(|| Stabiliser::new(&robot, &roles, &stand.q, params.stabiliser.settings()));
    let mut walker = Walker::standing(Arc::new(robot), &roles, stand);
    walker.set_settings(all.cost);
    let ctx = walker.context().cloned().context(
        "the robot has no feet to walk on (the sole frames of robot.left_sole and \
         robot.right_sole, with foot boxes or robot.sole_rectangle)",
    )?;
    // The optimiser's starting gait times a walking tick before the stream starts.
    let timing_gait = GaitProblem::from_params(ctx.clone(), &all, None)
        .ok()
        .and_then(|p| p.plan(p.initial()))
        .map(Arc::new);
    let cache = GaitCache::configured(&all.node.gait_cache_dir);
    let service = GaitService::new(all, ctx)
        .with_priority(priority)
        .with_cache(cache);
    let parameters = Some(service.shared_params());
    let optimiser: Box<dyn GaitOptimiser> = Box::new(service);
    node::run(NodeSetup {
        params,
        domain_id,
        mapping,
        walker,
        optimiser,
        shutdown,
        notes,
        names,
        use_sim_time,
        crouch: Some(crouch),
        stabiliser,
        timing_gait,
        parameters,
        log_level,
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn split(v: &[&str]) -> (Vec<OsString>, RosArgs) {
        split_ros_args(v.iter().map(OsString::from))
    }

    #[test]
    fn launch_style_arguments() {
        let (ours, ros) = split(&[
            "re-gait",
            "--ros-args",
            "-r",
            "__node:=re_gait",
            "--params-file",
            "/tmp/p.yaml",
        ]);
        assert_eq!(ours, vec![OsString::from("re-gait")]);
        assert_eq!(ros.params_files, vec![PathBuf::from("/tmp/p.yaml")]);
        assert_eq!(ros.remaps, vec![("__node".into(), "re_gait".into())]);
        assert!(ros.ignored.is_empty() && ros.problems.is_empty());
    }

    #[test]
    fn remaps_name_the_node_its_namespace_and_its_topics() {
        let (_, ros) = split(&[
            "re-gait",
            "--ros-args",
            "-r",
            "__ns:=/robot1",
            "--remap",
            "__node:=legs",
            "joint_trajectory:=/arm/joint_trajectory",
            "-r",
            "walk:=~/walk",
            "-p",
            "node.servo_rate_hz:=50",
        ]);
        let names = ros_names(&ros);
        assert_eq!(names.node_fqn(), "/robot1/legs");
        assert_eq!(names.resolve("joint_trajectory"), "/arm/joint_trajectory");
        assert_eq!(names.resolve("zmp"), "/robot1/zmp");
        assert_eq!(names.resolve("walk"), "/robot1/legs/walk");
        let p = with_overrides(Params::default(), &ros.params).expect("override");
        assert_eq!(p.node.servo_rate_hz, 50.0);
        let bad = |n: &str, v: &str| {
            with_overrides(Params::default(), &[(n.into(), v.into())])
                .expect_err(n)
                .to_string()
        };
        assert!(bad("node.servo_rate", "50").contains("no `node.servo_rate`"));
        assert!(bad("node.servo_rate_hz", "5000").contains("node.servo_rate_hz = 5000"));
        let (_, ros) = split(&["re-gait", "--ros-args", "-p", "x"]);
        assert_eq!(ros.problems.len(), 1, "{:?}", ros.problems);
    }

    #[test]
    fn ros_section_ends_at_double_dash() {
        let (ours, ros) = split(&[
            "re-gait",
            "node",
            "--ros-args",
            "--log-level",
            "info",
            "--",
            "--urdf",
            "x",
        ]);
        assert_eq!(ours.len(), 4);
        assert_eq!(ros.log_levels, ["info"]);
        assert!(ros.ignored.is_empty() && ros.problems.is_empty());
    }

    #[test]
    fn log_level_sets_the_node_level_bare_or_for_its_logger() {
        let level = |args: &[&str]| {
            let mut v = vec!["re-gait", "--ros-args"];
            v.extend(args);
            let (_, ros) = split(&v);
            let names = ros_names(&ros);
            let mut notes = Vec::new();
            log_level(&ros, &names, &mut notes).map(|l| (l, notes))
        };
        assert_eq!(level(&[]).expect("none").0, LogLevel::Info);
        assert_eq!(
            level(&["--log-level", "WARN"]).expect("warn").0,
            LogLevel::Warn
        );
        let (l, notes) = level(&[
            "--log-level",
            "re_gait:=error",
            "--log-level",
            "debug",
            "--log-level",
            "rcl:=debug",
        ])
        .expect("per logger");
        assert_eq!(l, LogLevel::Error, "the node's own logger wins");
        assert!(
            notes.len() == 1 && notes[0].contains("no logger `rcl`"),
            "{notes:?}"
        );
        let (l, _) = level(&[
            "-r",
            "__ns:=/robot1",
            "-r",
            "__node:=legs",
            "--log-level",
            "robot1.legs:=fatal",
        ])
        .expect("dotted");
        assert_eq!(l, LogLevel::Fatal);
        let e = level(&["--log-level", "loud"]).expect_err("bad level");
        let e = format!("{e:#}");
        assert!(
            e.contains("--log-level loud") && e.contains("debug, info"),
            "{e}"
        );
        let (_, ros) = split(&["re-gait", "--ros-args", "--log-level"]);
        assert_eq!(ros.problems, ["--log-level needs a level"]);
    }

    #[test]
    fn unknown_ros_argument_is_a_problem() {
        let (_, ros) = split(&["re-gait", "--ros-args", "--bogus"]);
        assert_eq!(ros.problems.len(), 1);
        let a = NodeArgs::default();
        assert!(params_path(&a, &ros).is_err());
    }

    #[test]
    fn two_params_files_are_refused() {
        let (_, ros) = split(&["re-gait", "--ros-args", "--params-file", "a"]);
        let a = NodeArgs {
            params: Some("b".into()),
            urdf: None,
            record: None,
        };
        assert!(params_path(&a, &ros).is_err());
    }
}

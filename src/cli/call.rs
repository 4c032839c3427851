//! `re-gait call optimize [--step-length M ...] [--apply] [--service]`, `re-gait call walk
//! true|false` and `re-gait call reset`: clients of the node's `/optimize_gait` action and its
//! services for machines without the ROS 2 command line, in either service mapping. `optimize` sends a goal to the
//! action and shows its feedback as the progress of `re-gait optimize` (a bar on a terminal, a
//! line per iteration elsewhere); Ctrl-C (SIGINT or SIGTERM) cancels the goal, and the best so far
//! is printed; `--service` calls the service instead (one answer at the end).
//! The answer (the action's result has the service answer's fields) is printed as YAML on
//! stdout; an answer with `success: false` also exits 1 with its message on stderr.

use super::progress::{Progress, Style};
use anyhow::{Context as _, Result, anyhow, bail};
use re_gait::exec;
use re_gait::exec::block_on_until;
use re_gait::msgs::{
    OptimizeGait, OptimizeGaitAction, OptimizeGaitFeedback, OptimizeGaitGoal, OptimizeGaitRequest,
    OptimizeGaitResponse, OptimizeGaitResult, RosAction, RosService, SetBool, SetBoolRequest,
    Trigger, TriggerRequest,
};
use re_gait::node::{self, Mapping, ServiceMappingParam, config};
use re_gait::optim::{IterationReport, Observer};
use ros2_client::action::{ActionClientQosPolicies, GoalStatusEnum};
use ros2_client::{
    ActionTypeName, Context, ContextOptions, Message, Node, NodeName, NodeOptions, ServiceTypeName,
};
use signal_hook::consts::{SIGINT, SIGTERM};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Options of `re-gait call`.
#[derive(clap::Args, Debug)]
pub struct CallArgs {
    /// The service to call.
    #[command(subcommand)]
    pub service: CallService,
    /// Service mapping: enhanced, cyclone, or auto (cyclone when
    /// RMW_IMPLEMENTATION=rmw_cyclonedds_cpp).
    #[arg(long, global = true, default_value = "auto", value_parser = parse_mapping)]
    pub mapping: ServiceMappingParam,
    /// How long to wait for the server and its answer, s (default 10 for walk and reset, 600 for
    /// optimize).
    #[arg(long, global = true, value_name = "S")]
    pub timeout_s: Option<f64>,
}

/// The services.
#[derive(clap::Subcommand, Debug)]
pub enum CallService {
    /// /optimize_gait: optimise the gait (0 keeps the node's configured value) and, with --apply,
    /// stream it.
    Optimize(OptimizeArgs),
    /// /walk: true to walk with the current gait, false to stop at the next double support.
    Walk {
        /// true or false.
        #[arg(value_parser = parse_bool, action = clap::ArgAction::Set)]
        walk: bool,
    },
    /// /reset: after a fall, once the robot stands again, leave the fallen state (the stream
    /// returns to the stand and /walk true is accepted again).
    Reset,
}

/// The fields of an OptimizeGait request.
#[derive(clap::Args, Debug, Default)]
pub struct OptimizeArgs {
    /// Forward displacement of one step, m.
    #[arg(long, default_value_t = 0.0)]
    pub step_length: f64,
    /// Swing-foot clearance at the apex, m.
    #[arg(long, default_value_t = 0.0)]
    pub step_height: f64,
    /// Duration of one step, s.
    #[arg(long, default_value_t = 0.0)]
    pub step_period: f64,
    /// beta_f in [0, 1].
    #[arg(long, default_value_t = 0.0)]
    pub zmp_weight: f64,
    /// Population P.
    #[arg(long, default_value_t = 0)]
    pub population: u32,
    /// Selected Q, 2 <= Q < P.
    #[arg(long, default_value_t = 0)]
    pub selected: u32,
    /// alpha in (0, 1].
    #[arg(long, default_value_t = 0.0)]
    pub learning_rate: f64,
    /// Generations.
    #[arg(long, default_value_t = 0)]
    pub iterations: u32,
    /// Seed (0: a fresh one, reported back).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Stream the result.
    #[arg(long)]
    pub apply: bool,
    /// Where the search starts: cold (the initial guess; a request the node's gait cache has
    /// answered before is answered from it) or warm (the nearest cached gait).
    #[arg(long, default_value = "cold", value_parser = ["cold", "warm"])]
    pub start: String,
    /// Call the /optimize_gait service rather than send a goal to the action (no progress).
    #[arg(long)]
    pub service: bool,
    /// Show no progress.
    #[arg(long)]
    pub quiet: bool,
}

impl OptimizeArgs {
    fn request(&self) -> OptimizeGaitRequest {
        OptimizeGaitRequest {
            step_length: self.step_length,
            step_height: self.step_height,
            step_period: self.step_period,
            zmp_weight: self.zmp_weight,
            population: self.population,
            selected: self.selected,
            learning_rate: self.learning_rate,
            iterations: self.iterations,
            seed: self.seed,
            apply: self.apply,
            start: self.start.clone(),
        }
    }
}

fn parse_bool(s: &str) -> Result<bool, String> {
    match s.to_ascii_lowercase().as_str() {
        "true" | "1" | "on" | "yes" => Ok(true),
        "false" | "0" | "off" | "no" => Ok(false),
        _ => Err(format!("`{s}` is not true or false")),
    }
}

fn parse_mapping(s: &str) -> Result<ServiceMappingParam, String> {
    match s {
        "enhanced" => Ok(ServiceMappingParam::Enhanced),
        "cyclone" => Ok(ServiceMappingParam::Cyclone),
        "auto" => Ok(ServiceMappingParam::Auto),
        _ => Err(format!("`{s}` is not enhanced, cyclone or auto")),
    }
}

/// Call the service and print the answer.
pub fn run(args: CallArgs) -> Result<()> {
    let timeout = |default_s: f64| -> Result<Duration> {
        let s = args.timeout_s.unwrap_or(default_s);
        Duration::try_from_secs_f64(s)
            .ok()
            .filter(|d| !d.is_zero())
            .ok_or_else(|| anyhow!("--timeout-s {s} is not a positive number of seconds"))
    };
    match &args.service {
        CallService::Walk { walk } => {
            let req = SetBoolRequest { data: *walk };
            let resp = call::<SetBool>("walk", &args, req, timeout(10.0)?)?;
            print!("{}", serde_yaml::to_string(&resp)?);
            if !resp.success {
                bail!("/walk answered success = false: {}", resp.message);
            }
        }
        CallService::Reset => {
            let resp = call::<Trigger>("reset", &args, TriggerRequest::default(), timeout(10.0)?)?;
            print!("{}", serde_yaml::to_string(&resp)?);
            if !resp.success {
                bail!("/reset answered success = false: {}", resp.message);
            }
        }
        CallService::Optimize(o) => {
            let resp: OptimizeGaitResponse = if o.service {
                call::<OptimizeGait>("optimize_gait", &args, o.request(), timeout(600.0)?)?
            } else {
                let progress = Progress::remote(Style::for_stderr(o.quiet));
                optimize(&args, o.request().into(), progress, timeout(600.0)?)?
            };
            print!("{}", serde_yaml::to_string(&resp)?);
            if !resp.success {
                bail!("/optimize_gait answered success = false: {}", resp.message);
            }
        }
    }
    Ok(())
}

/// A participant and node of our own, its spinner running; the domain and the mapping.
fn client_node(args: &CallArgs) -> Result<(Node, u16, Mapping)> {
    let domain = config::domain_id_from_env()?;
    let mapping = args.mapping.resolve_from_env();
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain))
        .map_err(|e| anyhow!("DDS participant: {e}"))?;
    let name = NodeName::new("/", &format!("re_gait_call_{}", std::process::id()))
        .map_err(|e| anyhow!("node name: {e}"))?;
    let client_node = ctx
        .new_node(name, NodeOptions::new().enable_rosout(false))
        .map_err(|e| anyhow!("DDS node: {e}"))?;
    Ok((client_node, domain, mapping))
}

fn spin(client_node: &mut Node) -> Result<()> {
    let spinner = client_node
        .spinner()
        .map_err(|e| anyhow!("DDS spinner: {e}"))?;
    std::thread::Builder::new()
        .name("re_gait call spinner".into())
        .spawn(move || {
            let _ = exec::block_on(spinner.spin());
        })
        .context("starting the spinner thread")?;
    Ok(())
}

/// The other mapping's name, for the hint when no answer comes.
fn other(mapping: Mapping) -> &'static str {
    match mapping {
        Mapping::Enhanced => "cyclone",
        Mapping::Cyclone => "enhanced",
    }
}

/// One call: a participant of our own, wait for the server, send, wait for the answer.
fn call<S: RosService>(
    service: &str,
    args: &CallArgs,
    request: S::Request,
    timeout: Duration,
) -> Result<S::Response>
where
    S::Request: Message + Clone + 'static,
    S::Response: Message + 'static,
{
    let ty = S::DEFINITION;
    let deadline = Instant::now() + timeout;
    let (mut client_node, domain, mapping) = client_node(args)?;
    let client = client_node
        .create_client::<S::Request, S::Response>(
            node::ros_mapping(mapping),
            &node::root_name(service)?,
            &ServiceTypeName::new(ty.package, ty.name),
            node::service_qos(),
            node::service_qos(),
        )
        .map_err(|e| anyhow!("/{service} client: {e}"))?;
    spin(&mut client_node)?;
    let secs = timeout.as_secs_f64();
    exec::block_on_until(client.wait_for_service(&client_node), deadline).ok_or_else(|| {
        anyhow!(
            "no /{service} server on ROS_DOMAIN_ID {domain} within {secs} s \
             (is the node running, in the {} mapping?)",
            mapping.name()
        )
    })?;
    // Our reply reader is announced with the request reader we just matched; give the server a
    // moment to match it too, or the answer would go to no one.
    std::thread::sleep(Duration::from_millis(100));
    exec::block_on_until(client.async_call_service(request), deadline)
        .ok_or_else(|| {
            anyhow!(
                "/{service} did not answer within {secs} s (a server in the other mapping \
                 matches but never answers: try --mapping {})",
                other(mapping)
            )
        })?
        .map_err(|e| anyhow!("/{service}: {e:?}"))
}

/// A feedback message as the progress display takes it (only the best so far is known).
fn report(f: &OptimizeGaitFeedback) -> IterationReport {
    IterationReport {
        iteration: f.iteration,
        evaluations: f.evaluations,
        best: f64::NAN,
        mean: f64::NAN,
        best_so_far: f.best_cost,
        feasible: f.feasible,
        tracked_mean: f64::NAN,
        tracked_sigma: f64::NAN,
    }
}

/// Send `goal` to the action `/optimize_gait`, show its feedback on `progress`, and wait for the
/// result: the answer, as the service's.
fn optimize(
    args: &CallArgs,
    goal: OptimizeGaitGoal,
    mut progress: Progress,
    timeout: Duration,
) -> Result<OptimizeGaitResponse> {
    let deadline = Instant::now() + timeout;
    let secs = timeout.as_secs_f64();
    let (mut client_node, domain, mapping) = client_node(args)?;
    let ty = OptimizeGaitAction::DEFINITION;
    let qos = ActionClientQosPolicies {
        goal_service: node::service_qos(),
        result_service: node::service_qos(),
        cancel_service: node::service_qos(),
        feedback_subscription: node::service_qos(),
        status_subscription: node::service_qos(),
    };
    let client = client_node
        .create_action_client::<OptimizeGaitGoal, OptimizeGaitResult, OptimizeGaitFeedback>(
            node::ros_mapping(mapping),
            &node::root_name("optimize_gait")?,
            &ActionTypeName::new(ty.package, ty.name),
            qos,
        )
        .map_err(|e| anyhow!("/optimize_gait action client: {e}"))?;
    spin(&mut client_node)?;
    let servers = async {
        client.goal_client().wait_for_service(&client_node).await;
        client.result_client().wait_for_service(&client_node).await;
    };
    block_on_until(servers, deadline).ok_or_else(|| {
        anyhow!(
            "no /optimize_gait action server on ROS_DOMAIN_ID {domain} within {secs} s (is the \
             node running, in the {} mapping? --service calls the service)",
            mapping.name()
        )
    })?;
    // As in `call`: let the server match our reply readers and feedback subscription too.
    std::thread::sleep(Duration::from_millis(200));
    let (goal_id, answer) = block_on_until(client.async_send_goal(goal), deadline)
        .ok_or_else(|| {
            anyhow!(
                "/optimize_gait did not answer the goal within {secs} s (try --mapping {})",
                other(mapping)
            )
        })?
        .map_err(|e| anyhow!("/optimize_gait goal: {e:?}"))?;
    if !answer.accepted {
        bail!(
            "/optimize_gait rejected the goal: an optimisation is running (requests are not \
             queued; the node's log says more)"
        );
    }
    let asked = client
        .request_result(goal_id)
        .map_err(|e| anyhow!("/optimize_gait result request: {e:?}"))?;
    // The first SIGINT or SIGTERM cancels the goal; a second one ends this program at once.
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        signal_hook::flag::register_conditional_default(sig, Arc::clone(&stop))
            .and_then(|_| signal_hook::flag::register(sig, Arc::clone(&stop)))
            .context("installing the signal handlers")?;
    }
    let mut canceled = false;
    let mut planned = 0;
    loop {
        if stop.load(Ordering::SeqCst) && !canceled {
            canceled = true;
            progress.finish();
            eprintln!("canceling the goal: the node answers the best so far");
            client
                .cancel_goal(goal_id)
                .map_err(|e| anyhow!("/optimize_gait cancel: {e:?}"))?;
        }
        while let Ok(Some(f)) = client.receive_feedback(goal_id) {
            if f.planned_iterations != planned {
                planned = f.planned_iterations;
                progress.on_start(planned);
            }
            progress.on_iteration(&report(&f));
        }
        match client.receive_result(asked) {
            Ok(Some((status, result))) => {
                progress.finish();
                let mut response = OptimizeGaitResponse::from(result);
                if status == GoalStatusEnum::Canceled && response.success {
                    response.success = false;
                }
                return Ok(response);
            }
            Ok(None) => {}
            Err(e) => bail!("/optimize_gait result: {e:?}"),
        }
        if Instant::now() >= deadline {
            bail!("/optimize_gait: no result within {secs} s");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{Args, FromArgMatches};

    fn parse(v: &[&str]) -> CallArgs {
        let cmd = CallArgs::augment_args(clap::Command::new("call"));
        let m = cmd.try_get_matches_from(v).expect("parses");
        CallArgs::from_arg_matches(&m).expect("fits")
    }

    #[test]
    fn definition_is_consistent() {
        CallArgs::augment_args(clap::Command::new("call")).debug_assert();
    }

    #[test]
    fn walk_takes_a_boolean() {
        let a = parse(&["call", "walk", "false", "--mapping", "cyclone"]);
        assert!(matches!(a.service, CallService::Walk { walk: false }));
        assert_eq!(a.mapping, ServiceMappingParam::Cyclone);
        assert!(matches!(
            parse(&["call", "walk", "on"]).service,
            CallService::Walk { walk: true }
        ));
    }

    #[test]
    fn reset_takes_no_argument() {
        assert!(matches!(
            parse(&["call", "reset", "--timeout-s", "3"]).service,
            CallService::Reset
        ));
        let cmd = CallArgs::augment_args(clap::Command::new("call"));
        assert!(cmd.try_get_matches_from(["call", "reset", "now"]).is_err());
    }

    #[test]
    fn optimize_takes_the_action_unless_told_the_service() {
        let pick = |v: &[&str]| match parse(v).service {
            CallService::Optimize(o) => (o.service, o.quiet),
            _ => panic!("optimize expected"),
        };
        assert_eq!(pick(&["call", "optimize"]), (false, false));
        assert_eq!(pick(&["call", "optimize", "--service"]), (true, false));
        assert_eq!(pick(&["call", "optimize", "--quiet"]), (false, true));
    }

    #[test]
    fn optimize_fields_reach_the_request() {
        let a = parse(&[
            "call",
            "optimize",
            "--step-length",
            "0.05",
            "--apply",
            "--seed",
            "7",
        ]);
        let CallService::Optimize(o) = a.service else {
            panic!("optimize expected");
        };
        let r = o.request();
        assert!((r.step_length - 0.05).abs() < 1e-12);
        assert!(r.apply);
        assert_eq!(r.seed, 7);
        assert_eq!(r.population, 0);
    }
}

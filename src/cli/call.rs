//! `re-gait call optimize [--step-length M ...] [--apply]` and `re-gait call walk true|false`:
//! clients of the node's services for machines without the ROS 2 command line, in either service
//! mapping. The answer is printed as YAML on stdout; an answer with `success: false` also exits 1
//! with its message on stderr.

use anyhow::{Context as _, Result, anyhow, bail};
use re_gait::exec;
use re_gait::msgs::{
    OptimizeGait, OptimizeGaitRequest, OptimizeGaitResponse, RosService, SetBool, SetBoolRequest,
};
use re_gait::node::{self, ServiceMappingParam, config};
use ros2_client::{Context, ContextOptions, Message, NodeName, NodeOptions, ServiceTypeName};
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
    /// How long to wait for the server and its answer, s (default 10 for walk, 600 for optimize).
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
        CallService::Optimize(o) => {
            let resp: OptimizeGaitResponse =
                call::<OptimizeGait>("optimize_gait", &args, o.request(), timeout(600.0)?)?;
            print!("{}", serde_yaml::to_string(&resp)?);
            if !resp.success {
                bail!("/optimize_gait answered success = false: {}", resp.message);
            }
        }
    }
    Ok(())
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
    let domain = config::domain_id_from_env()?;
    let mapping = args.mapping.resolve_from_env();
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain))
        .map_err(|e| anyhow!("DDS participant: {e}"))?;
    let name = NodeName::new("/", &format!("re_gait_call_{}", std::process::id()))
        .map_err(|e| anyhow!("node name: {e}"))?;
    let mut client_node = ctx
        .new_node(name, NodeOptions::new().enable_rosout(false))
        .map_err(|e| anyhow!("DDS node: {e}"))?;
    let client = client_node
        .create_client::<S::Request, S::Response>(
            node::ros_mapping(mapping),
            &node::root_name(service)?,
            &ServiceTypeName::new(ty.package, ty.name),
            node::service_qos(),
            node::service_qos(),
        )
        .map_err(|e| anyhow!("/{service} client: {e}"))?;
    let spinner = client_node
        .spinner()
        .map_err(|e| anyhow!("DDS spinner: {e}"))?;
    std::thread::Builder::new()
        .name("re_gait call spinner".into())
        .spawn(move || {
            let _ = exec::block_on(spinner.spin());
        })
        .context("starting the spinner thread")?;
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
                match mapping {
                    node::Mapping::Enhanced => "cyclone",
                    node::Mapping::Cyclone => "enhanced",
                }
            )
        })?
        .map_err(|e| anyhow!("/{service}: {e:?}"))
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

//! The node's ROS 2 parameters: the params tree ([`crate::app::params`]) flattened with dots
//! (`gait.step_length_m`, `optimizer.iterations`, `node.servo_rate_hz`, ...), read from the
//! validated parameters themselves ([`Params::leaves`]), so that a field added to the schema is
//! a parameter with no code here (`use_sim_time`, which every ROS 2 node has, among them). They are served
//! as rcl_interfaces' six parameter services under the node's name (`/re_gait/list_parameters`,
//! ...), with the node's own service mapping, on a thread of their own:
//!
//! - list, get and get types: the leaves and their values now;
//! - describe: the type, a description (the comment after the key in `params/robo_erectus.yaml`),
//!   whether it is read-only, and the range where the validation has a simple bound
//!   ([`Params::bounds`]);
//! - set and set atomically: only the leaves [`fixed_at_start`] lets change (the gait, cost and
//!   optimiser settings, which each optimisation reads at its start); a value is validated with
//!   the params file's rules, so a refusal's reason is the error naming the field and the bound,
//!   and a refused set changes nothing. Accepted changes are published on `/parameter_events`.
//!
//! ros2-client's own parameter services are off when these run: they always use the Enhanced
//! mapping (so a Cyclone-mapped node's parameters were out of reach of rmw_cyclonedds tools), and
//! their descriptions carry no text, range or read-only flag.

mod table;

use super::{Log, NodeError, RosNames, dds, next_request, ros_mapping, service_qos};
use crate::app::params::{Mapping, SharedParams};
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::parameters::{ParameterValue, raw};
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, SetParametersAtomicallyResponse, SetParametersRequest,
    SetParametersResponse,
};
use ros2_client::{Context, Message, Node, Publisher, Server, ServiceTypeName};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;
use table::Table;

/// How often the serving thread looks whether it should stop.
const STOP_CHECK: Duration = Duration::from_millis(100);

const LIST: Token = Token(0);
const GET: Token = Token(1);
const TYPES: Token = Token(2);
const DESCRIBE: Token = Token(3);
const SET: Token = Token(4);
const SET_ATOMICALLY: Token = Token(5);

fn set_result(r: &Result<(), String>) -> raw::SetParametersResult {
    raw::SetParametersResult {
        successful: r.is_ok(),
        reason: r.as_ref().err().cloned().unwrap_or_default(),
    }
}

/// The six servers.
struct Servers {
    list: Server<ListParametersRequest, ListParametersResponse>,
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
}

fn server<Q, A>(
    node: &mut Node,
    names: &RosNames,
    mapping: Mapping,
    base: &str,
    ty: &str,
) -> Result<Server<Q, A>, NodeError>
where
    Q: Message + Clone + 'static,
    A: Message + 'static,
{
    node.create_server::<Q, A>(
        ros_mapping(mapping),
        &names.name(&format!("~/{base}"))?,
        &ServiceTypeName::new("rcl_interfaces", ty),
        service_qos(),
        service_qos(),
    )
    .map_err(dds("a parameter service"))
}

/// Answer every request waiting at `server` with `answer`.
fn serve<Q, A>(log: &Log, what: &str, server: &mut Server<Q, A>, mut answer: impl FnMut(Q) -> A)
where
    Q: Message + Clone + 'static,
    A: Message + 'static,
{
    let mut malformed = 0;
    while let Some((id, req)) = next_request(log, what, || server.receive_request(), &mut malformed)
    {
        if let Err(e) = server.send_response(id, answer(req)) {
            log.warn(&format!("{what}: cannot send the answer: {e}"));
        }
    }
}

/// The parameter services, made with the node's other endpoints and then served on their own
/// thread ([`Services::spawn`]).
pub(crate) struct Services {
    servers: Servers,
    poll: Poll,
    events: Publisher<raw::ParameterEvent>,
    table: Table,
    log: Log,
    /// The node's fully qualified name, as parameter events carry it.
    node: String,
}

impl Services {
    /// The services of `params` for `node`, with the node's mapping.
    pub(crate) fn new(
        node: &mut Node,
        ctx: &Context,
        names: &RosNames,
        mapping: Mapping,
        params: SharedParams,
        log: Log,
    ) -> Result<Services, NodeError> {
        let mut servers = Servers {
            list: server(node, names, mapping, "list_parameters", "ListParameters")?,
            get: server(node, names, mapping, "get_parameters", "GetParameters")?,
            types: server(
                node,
                names,
                mapping,
                "get_parameter_types",
                "GetParameterTypes",
            )?,
            describe: server(
                node,
                names,
                mapping,
                "describe_parameters",
                "DescribeParameters",
            )?,
            set: server(node, names, mapping, "set_parameters", "SetParameters")?,
            set_atomically: server(
                node,
                names,
                mapping,
                "set_parameters_atomically",
                "SetParametersAtomically",
            )?,
        };
        let events = node
            .create_publisher(&ctx.get_parameter_events_topic(), None)
            .map_err(dds("the /parameter_events writer"))?;
        let poll = Poll::new().map_err(dds("the parameters' poll"))?;
        let reg = poll.registry();
        let s = &mut servers;
        let polled = [
            reg.register(&mut s.list, LIST, Interest::READABLE),
            reg.register(&mut s.get, GET, Interest::READABLE),
            reg.register(&mut s.types, TYPES, Interest::READABLE),
            reg.register(&mut s.describe, DESCRIBE, Interest::READABLE),
            reg.register(&mut s.set, SET, Interest::READABLE),
            reg.register(&mut s.set_atomically, SET_ATOMICALLY, Interest::READABLE),
        ];
        for r in polled {
            r.map_err(dds("polling the parameter services"))?;
        }
        Ok(Services {
            servers,
            poll,
            events,
            table: Table::new(params),
            log,
            node: names.node_fqn(),
        })
    }

    /// Serve on a thread of its own until [`Serving::stop`].
    pub(crate) fn spawn(self) -> Result<Serving, NodeError> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("re_gait params".into())
            .spawn(move || self.run(&flag))
            .map_err(dds("the parameters' thread"))?;
        Ok(Serving { stop, thread })
    }

    fn run(mut self, stop: &AtomicBool) {
        let mut events = Events::with_capacity(8);
        while !stop.load(Ordering::Relaxed) {
            if let Err(e) = self.poll.poll(&mut events, Some(STOP_CHECK))
                && e.kind() != std::io::ErrorKind::Interrupted
            {
                self.log
                    .warn(&format!("parameter services: poll failed: {e}"));
                std::thread::sleep(STOP_CHECK);
            }
            for ev in events.iter() {
                self.answer(ev.token());
            }
        }
    }

    fn answer(&mut self, token: Token) {
        let (s, t, log) = (&mut self.servers, &self.table, &self.log);
        match token {
            LIST => serve(log, "list_parameters", &mut s.list, |r| {
                log.debug(&format!(
                    "list_parameters {:?} depth {}",
                    r.prefixes, r.depth
                ));
                ListParametersResponse {
                    result: t.list(&r.prefixes, r.depth),
                }
            }),
            GET => serve(log, "get_parameters", &mut s.get, |r| {
                log.debug(&format!("get_parameters {:?}", r.names));
                GetParametersResponse {
                    values: t.get(&r.names).into_iter().map(Into::into).collect(),
                }
            }),
            TYPES => serve(log, "get_parameter_types", &mut s.types, |r| {
                log.debug(&format!("get_parameter_types {:?}", r.names));
                GetParameterTypesResponse {
                    values: t
                        .get(&r.names)
                        .iter()
                        .map(ParameterValue::to_parameter_type_raw)
                        .collect(),
                }
            }),
            DESCRIBE => serve(log, "describe_parameters", &mut s.describe, |r| {
                log.debug(&format!("describe_parameters {:?}", r.names));
                DescribeParametersResponse {
                    values: t.describe(&r.names),
                }
            }),
            SET => {
                let mut changed = Vec::new();
                serve(log, "set_parameters", &mut s.set, |r| {
                    let (results, now) = t.set(&r.parameter);
                    for (p, res) in r.parameter.iter().zip(&results) {
                        report(log, &p.name, res);
                    }
                    changed.extend(now);
                    SetParametersResponse {
                        results: results.iter().map(set_result).collect(),
                    }
                });
                self.publish(changed);
            }
            SET_ATOMICALLY => {
                let mut changed = Vec::new();
                serve(
                    log,
                    "set_parameters_atomically",
                    &mut s.set_atomically,
                    |r| {
                        let res = t
                            .set_atomically(&r.parameter)
                            .map(|now| changed.extend(now));
                        let names: Vec<&str> =
                            r.parameter.iter().map(|p| p.name.as_str()).collect();
                        report(log, &names.join(", "), &res);
                        SetParametersAtomicallyResponse {
                            result: set_result(&res),
                        }
                    },
                );
                self.publish(changed);
            }
            _ => {}
        }
    }

    /// Say on `/parameter_events` which leaves changed.
    fn publish(&self, changed: Vec<raw::Parameter>) {
        if changed.is_empty() {
            return;
        }
        let event = raw::ParameterEvent {
            stamp: crate::msgs::Time::now(),
            node: self.node.clone(),
            new_parameters: Vec::new(),
            changed_parameters: changed,
            deleted_parameters: Vec::new(),
        };
        if let Err(e) = self.events.publish(event) {
            self.log
                .warn(&format!("/parameter_events: cannot publish: {e}"));
        }
    }
}

fn report(log: &Log, what: &str, result: &Result<(), String>) {
    match result {
        Ok(()) => log.info(&format!(
            "parameter {what} set: applies from the next /optimize_gait"
        )),
        Err(why) => log.warn(&format!("parameter {what} not set: {why}")),
    }
}

/// The thread serving the parameters.
pub(crate) struct Serving {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<()>,
}

impl Serving {
    /// End the thread (within [`STOP_CHECK`]) and wait for it.
    pub(crate) fn stop(self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.thread.join();
    }
}

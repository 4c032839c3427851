//! The action `/optimize_gait` (`re_gait_msgs/action/OptimizeGait`): the service's optimisation
//! with feedback after every iteration and a cancel, for work that takes seconds.
//!
//! ros2-client's plain [`ActionServer`] gives the action's three services and two topics; the
//! goal's life is kept here, on the node's thread, as the ROS 2 action design states it:
//!
//! - **A goal** is checked first, with the service's checks: a bad one is accepted and ended at
//!   once as ABORTED, its result's message naming the field and the bound (a rejection could
//!   not say why). A good one while an optimisation runs (a goal or a service request: they share
//!   the [`services::Worker`]) is **rejected**, and the reason logged. Otherwise it is accepted
//!   and EXECUTING on the worker.
//! - **Feedback**: the worker's observer ([`GoalObserver`]) hands each iteration to this thread
//!   (a channel and the poll's waker), which publishes it; so DDS is written from one thread.
//! - **A cancel** of the running goal (by id, by stamp, or all) is accepted (CANCELING); the
//!   observer ends the run after the iteration under way, and the goal ends CANCELED with the
//!   best so far, never applied. A cancel that comes after the last iteration still ends the
//!   goal CANCELED and unapplied.
//! - **The result** is the service's answer for the same request ([`OptimizeGaitResult`] from
//!   [`crate::msgs::OptimizeGaitResponse`]); SUCCEEDED when its `success` is true, else ABORTED.
//!   A result request for the running goal waits for its end; the last [`KEEP_RESULTS`] ended
//!   goals are kept for late requests (rcl keeps them 15 minutes; this node keeps them by
//!   count), and an unknown goal gets status UNKNOWN.
//!
//! The status topic carries the running goal and the kept ones after every change.

use super::services::{self, Done, Worker};
use super::servo::ServoCommand;
use super::{Log, NodeError, RosNames, dds, next_request, ros_mapping, service_qos};
use crate::msgs::{
    OptimizeGaitAction, OptimizeGaitFeedback, OptimizeGaitGoal, OptimizeGaitRequest,
    OptimizeGaitResponse, OptimizeGaitResult, RosAction, Time,
};
use crate::optim::{IterationReport, Observer};
use ros2_client::action::{
    ActionServer, ActionServerQosPolicies, CancelGoalRequest, CancelGoalResponse,
    GetResultResponse, GoalId, GoalInfo, GoalStatusEnum, SendGoalResponse,
};
use ros2_client::action_msgs::{CancelGoalResponseEnum, GoalStatus, GoalStatusArray};
use ros2_client::dds::rustdds::mio1::{Interest, Registry, Token, Waker};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{ActionTypeName, Node, QosProfile, RmwRequestId};
use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::time::Instant;

/// Ended goals whose results are kept for late result requests.
pub(crate) const KEEP_RESULTS: usize = 16;

/// Poll tokens of the action's three services.
pub(crate) const GOAL: Token = Token(10);
pub(crate) const CANCEL: Token = Token(11);
pub(crate) const RESULT: Token = Token(12);

type Server = ActionServer<OptimizeGaitGoal, OptimizeGaitResult, OptimizeGaitFeedback>;

/// The goal under way.
struct Running {
    id: GoalId,
    accepted: Time,
    /// A cancel was accepted: CANCELING until it ends.
    canceling: bool,
    /// Read by the observer after every iteration.
    cancel: Arc<AtomicBool>,
}

/// An ended goal, kept for result requests and the status topic.
struct Ended {
    id: GoalId,
    accepted: Time,
    status: GoalStatusEnum,
    result: OptimizeGaitResult,
}

/// The action server and the goals it knows.
pub(crate) struct GoalServer {
    server: Server,
    running: Option<Running>,
    ended: VecDeque<Ended>,
    /// Result requests for the running goal, answered when it ends.
    waiting: Vec<(RmwRequestId, GoalId)>,
    feedback_tx: Sender<(GoalId, OptimizeGaitFeedback)>,
    feedback: Receiver<(GoalId, OptimizeGaitFeedback)>,
    waker: Arc<Waker>,
}

/// Feedback: reliable (rcl's default for it) but never blocking the node's thread, keep-last 10.
fn feedback_qos() -> QosProfile {
    service_qos().reliability_reliable(WhenFull::Fail)
}

/// Status: reliable, transient-local, keep-last 1 (rcl's status default), so that a client that
/// joins late sees the goals' states.
fn status_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// Whether a cancel request for `target` covers the goal `id` accepted at `accepted`: a zero id
/// and a zero stamp mean every goal, a stamp every goal accepted at or before it, an id that goal.
fn cancels(target: &GoalInfo, id: GoalId, accepted: Time) -> bool {
    let by_id = target.goal_id == id;
    let by_stamp = target.stamp != Time::ZERO && accepted <= target.stamp;
    let all = target.goal_id == GoalId::ZERO && target.stamp == Time::ZERO;
    all || by_id || by_stamp
}

/// The goal a cancel request names. ros2-client 0.12.1 keeps the request's one field private,
/// so it is read back through its own serde form.
fn cancel_target(request: &CancelGoalRequest) -> Result<GoalInfo, String> {
    #[derive(serde::Deserialize)]
    struct Open {
        goal_info: GoalInfo,
    }
    let value = serde_json::to_value(request).map_err(|e| e.to_string())?;
    serde_json::from_value::<Open>(value)
        .map(|o| o.goal_info)
        .map_err(|e| e.to_string())
}

impl GoalServer {
    /// The action `optimize_gait` (resolved by `names`) on `node`; `waker` wakes the node's poll
    /// when feedback is ready.
    pub(crate) fn create(
        node: &mut Node,
        names: &RosNames,
        mapping: super::Mapping,
        waker: Arc<Waker>,
    ) -> Result<GoalServer, NodeError> {
        let ty = OptimizeGaitAction::DEFINITION;
        let qos = ActionServerQosPolicies {
            goal_service: service_qos(),
            result_service: service_qos(),
            cancel_service: service_qos(),
            feedback_publisher: feedback_qos(),
            status_publisher: status_qos(),
        };
        let server = node
            .create_action_server(
                ros_mapping(mapping),
                &names.name("optimize_gait")?,
                &ActionTypeName::new(ty.package, ty.name),
                qos,
            )
            .map_err(dds("the action server"))?;
        let (feedback_tx, feedback) = mpsc::channel();
        Ok(GoalServer {
            server,
            running: None,
            ended: VecDeque::with_capacity(KEEP_RESULTS + 1),
            waiting: Vec::new(),
            feedback_tx,
            feedback,
            waker,
        })
    }

    /// Register the three services with the node's poll ([`GOAL`], [`CANCEL`], [`RESULT`]).
    pub(crate) fn register(&mut self, reg: &Registry) -> Result<(), NodeError> {
        reg.register(self.server.goal_server(), GOAL, Interest::READABLE)
            .map_err(dds("polling the action's goals"))?;
        reg.register(self.server.cancel_server(), CANCEL, Interest::READABLE)
            .map_err(dds("polling the action's cancels"))?;
        reg.register(self.server.result_server(), RESULT, Interest::READABLE)
            .map_err(dds("polling the action's results"))
    }

    /// Read the goals waiting: check, reject or start each. `stops` is the servo loop's count of
    /// `/walk false` now.
    pub(crate) fn serve_goals(&mut self, worker: &mut Worker, stops: u64, log: &Log) {
        let mut malformed = 0;
        while let Some((req_id, sent)) = next_request(
            log,
            "/optimize_gait goal",
            || self.server.receive_goal(),
            &mut malformed,
        ) {
            let id = sent.goal_id;
            let request = OptimizeGaitRequest::from(sent.goal);
            if self.knows(id) {
                log.warn(&format!(
                    "/optimize_gait goal {id:?} rejected: a duplicate goal id"
                ));
                self.respond(req_id, false, log);
                continue;
            }
            if let Err(why) = worker.check(&request) {
                log.warn(&format!("/optimize_gait goal {id:?} refused: {why}"));
                let accepted = self.respond(req_id, true, log);
                self.end(id, accepted, GoalStatusEnum::Aborted, refused(why), log);
                continue;
            }
            if let Err(why) = worker.idle() {
                log.warn(&format!("/optimize_gait goal {id:?} rejected: {why}"));
                self.respond(req_id, false, log);
                continue;
            }
            let cancel = Arc::new(AtomicBool::new(false));
            let observer = GoalObserver {
                goal: id,
                tx: self.feedback_tx.clone(),
                waker: Arc::clone(&self.waker),
                cancel: Arc::clone(&cancel),
                started: Instant::now(),
                planned: request.iterations,
            };
            let started = worker.submit_goal(id, request, stops, Box::new(observer));
            let accepted = self.respond(req_id, true, log);
            match started {
                Ok(()) => {
                    log.info(&format!("/optimize_gait goal {id:?}: optimising"));
                    self.running = Some(Running {
                        id,
                        accepted,
                        canceling: false,
                        cancel,
                    });
                    self.publish_statuses(log);
                }
                Err(why) => {
                    log.warn(&format!("/optimize_gait goal {id:?} failed: {why}"));
                    self.end(id, accepted, GoalStatusEnum::Aborted, refused(why), log);
                }
            }
        }
    }

    /// Answer a goal request; the stamp of acceptance.
    fn respond(&self, req_id: RmwRequestId, accepted: bool, log: &Log) -> Time {
        let stamp = Time::now();
        if let Err(e) = self
            .server
            .send_goal_response(req_id, SendGoalResponse { accepted, stamp })
        {
            log.warn(&format!("/optimize_gait: cannot answer a goal: {e:?}"));
        }
        stamp
    }

    fn knows(&self, id: GoalId) -> bool {
        self.running.as_ref().is_some_and(|r| r.id == id) || self.ended.iter().any(|e| e.id == id)
    }

    /// Read the cancel requests waiting and answer each.
    pub(crate) fn serve_cancels(&mut self, log: &Log) {
        let mut malformed = 0;
        while let Some((req_id, request)) = next_request(
            log,
            "/optimize_gait cancel",
            || self.server.receive_cancel_request(),
            &mut malformed,
        ) {
            let response = match cancel_target(&request) {
                Ok(target) => self.cancel(&target, log),
                Err(e) => {
                    log.warn(&format!(
                        "/optimize_gait: an unreadable cancel request: {e}"
                    ));
                    CancelGoalResponse {
                        return_code: CancelGoalResponseEnum::Rejected,
                        goals_canceling: Vec::new(),
                    }
                }
            };
            if let Err(e) = self.server.send_cancel_response(req_id, response) {
                log.warn(&format!("/optimize_gait: cannot answer a cancel: {e:?}"));
            }
        }
    }

    /// Cancel the running goal if `target` covers it; the answer, with rcl's return codes.
    fn cancel(&mut self, target: &GoalInfo, log: &Log) -> CancelGoalResponse {
        let answer = |return_code, goals_canceling| CancelGoalResponse {
            return_code,
            goals_canceling,
        };
        if let Some(r) = self.running.as_mut()
            && cancels(target, r.id, r.accepted)
        {
            r.cancel.store(true, Ordering::SeqCst);
            let info = GoalInfo {
                goal_id: r.id,
                stamp: r.accepted,
            };
            if !r.canceling {
                r.canceling = true;
                log.info(&format!("/optimize_gait goal {:?}: canceling", r.id));
                self.publish_statuses(log);
            }
            return answer(CancelGoalResponseEnum::None, vec![info]);
        }
        let code = if target.goal_id == GoalId::ZERO {
            CancelGoalResponseEnum::Rejected
        } else if self.ended.iter().any(|e| e.id == target.goal_id) {
            CancelGoalResponseEnum::GoalTerminated
        } else {
            CancelGoalResponseEnum::UnknownGoal
        };
        answer(code, Vec::new())
    }

    /// Read the result requests waiting: answer those of ended goals, keep those of the running
    /// one for its end.
    pub(crate) fn serve_results(&mut self, log: &Log) {
        let mut malformed = 0;
        while let Some((req_id, request)) = next_request(
            log,
            "/optimize_gait result",
            || self.server.receive_result_request(),
            &mut malformed,
        ) {
            let id = request.goal_id;
            if self.running.as_ref().is_some_and(|r| r.id == id) {
                self.waiting.push((req_id, id));
                continue;
            }
            let (status, result) = match self.ended.iter().find(|e| e.id == id) {
                Some(e) => (e.status, e.result.clone()),
                None => (GoalStatusEnum::Unknown, OptimizeGaitResult::default()),
            };
            self.send_result(req_id, status, result, log);
        }
    }

    fn send_result(
        &self,
        req_id: RmwRequestId,
        status: GoalStatusEnum,
        result: OptimizeGaitResult,
        log: &Log,
    ) {
        if let Err(e) = self
            .server
            .send_result(req_id, GetResultResponse { status, result })
        {
            log.warn(&format!("/optimize_gait: cannot send a result: {e:?}"));
        }
    }

    /// Publish the feedback the observer has handed over, for the running goal only.
    pub(crate) fn pump_feedback(&mut self) {
        while let Ok((id, feedback)) = self.feedback.try_recv() {
            if self.running.as_ref().is_some_and(|r| r.id == id) {
                // Refused only when a reader stopped acknowledging: that reader misses one.
                let _ = self.server.send_feedback(id, feedback);
            }
        }
    }

    /// End the goal `done` belongs to: its feedback first, then, canceled, the best so far
    /// unapplied; else applied as the service would ([`services::finish`]). The answer, as the
    /// service's.
    pub(crate) fn finish(
        &mut self,
        id: GoalId,
        done: Done,
        servo: &Sender<ServoCommand>,
        log: &Log,
    ) -> OptimizeGaitResponse {
        self.pump_feedback();
        let running = self.running.take_if(|r| r.id == id);
        let canceled = done.outcome.stopped
            || running
                .as_ref()
                .is_some_and(|r| r.cancel.load(Ordering::SeqCst));
        let accepted = running.map_or_else(Time::now, |r| r.accepted);
        let (status, response) = if canceled {
            let mut response = done.outcome.response;
            if !done.outcome.stopped {
                // The cancel came after the last iteration: the whole run's result, unapplied.
                response.success = false;
                response.message =
                    "not applied: canceled after the last iteration (the result of the whole run)"
                        .into();
            }
            (GoalStatusEnum::Canceled, response)
        } else {
            let response = services::finish(done, servo);
            let status = if response.success {
                GoalStatusEnum::Succeeded
            } else {
                GoalStatusEnum::Aborted
            };
            (status, response)
        };
        let mut result = response.clone();
        if let Some(full) = super::fit_one_datagram(&mut result) {
            log.info(&format!(
                "/optimize_gait action: the result's message, shortened to fit one datagram: {full}"
            ));
        }
        self.end(id, accepted, status, result.into(), log);
        response
    }

    /// Keep the goal's end, tell the status topic, answer the result requests that wait for it.
    fn end(
        &mut self,
        id: GoalId,
        accepted: Time,
        status: GoalStatusEnum,
        result: OptimizeGaitResult,
        log: &Log,
    ) {
        let (now, later): (Vec<_>, Vec<_>) = std::mem::take(&mut self.waiting)
            .into_iter()
            .partition(|(_, g)| *g == id);
        self.waiting = later;
        for (req_id, _) in now {
            self.send_result(req_id, status, result.clone(), log);
        }
        self.ended.push_back(Ended {
            id,
            accepted,
            status,
            result,
        });
        while self.ended.len() > KEEP_RESULTS {
            self.ended.pop_front();
        }
        self.publish_statuses(log);
    }

    fn publish_statuses(&self, log: &Log) {
        let running = self.running.iter().map(|r| GoalStatus {
            goal_info: GoalInfo {
                goal_id: r.id,
                stamp: r.accepted,
            },
            status: if r.canceling {
                GoalStatusEnum::Canceling
            } else {
                GoalStatusEnum::Executing
            },
        });
        let ended = self.ended.iter().map(|e| GoalStatus {
            goal_info: GoalInfo {
                goal_id: e.id,
                stamp: e.accepted,
            },
            status: e.status,
        });
        let status_list = ended.chain(running).collect();
        if let Err(e) = self
            .server
            .send_goal_statuses(GoalStatusArray { status_list })
        {
            log.warn(&format!(
                "/optimize_gait: cannot publish the goals' status: {e:?}"
            ));
        }
    }
}

/// A result that says why the goal did not run.
fn refused(why: String) -> OptimizeGaitResult {
    OptimizeGaitResponse::refused(why).into()
}

/// The worker's observer for one goal: each iteration becomes feedback for the node's thread,
/// and a cancel ends the run after the iteration under way.
struct GoalObserver {
    goal: GoalId,
    tx: Sender<(GoalId, OptimizeGaitFeedback)>,
    waker: Arc<Waker>,
    cancel: Arc<AtomicBool>,
    started: Instant,
    planned: u32,
}

impl Observer for GoalObserver {
    fn on_start(&mut self, planned_iterations: u32) {
        self.planned = planned_iterations;
    }

    fn on_iteration(&mut self, r: &IterationReport) {
        let feedback = OptimizeGaitFeedback {
            iteration: r.iteration,
            planned_iterations: self.planned,
            evaluations: r.evaluations,
            best_cost: r.best_so_far,
            feasible: r.feasible,
            elapsed: self.started.elapsed().as_secs_f64(),
        };
        // The node's thread has gone only at shutdown; a failed wake delays the feedback to the
        // next poll timeout.
        if self.tx.send((self.goal, feedback)).is_ok() {
            let _ = self.waker.wake();
        }
    }

    fn should_stop(&mut self) -> bool {
        self.cancel.load(Ordering::SeqCst)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A goal id whose last byte is `n` (zero: the nil id).
    fn id(n: u8) -> GoalId {
        let mut bytes = [0u8; 16];
        bytes[15] = n;
        serde_json::from_value(serde_json::json!({ "uuid": bytes })).expect("a uuid")
    }

    fn info(goal: u8, stamp_ns: i64) -> GoalInfo {
        GoalInfo {
            goal_id: id(goal),
            stamp: Time::from_nanos(stamp_ns),
        }
    }

    #[test]
    fn a_cancel_covers_by_id_by_stamp_or_all() {
        let (goal, accepted) = (id(7), Time::from_nanos(5_000));
        assert_eq!(id(0), GoalId::ZERO);
        // Nil id, zero stamp: every goal.
        assert!(cancels(&info(0, 0), goal, accepted));
        // Its id.
        assert!(cancels(&info(7, 0), goal, accepted));
        assert!(!cancels(&info(8, 0), goal, accepted));
        // Accepted at or before the stamp.
        assert!(cancels(&info(0, 5_000), goal, accepted));
        assert!(!cancels(&info(0, 4_999), goal, accepted));
        // Either.
        assert!(cancels(&info(8, 6_000), goal, accepted));
        assert!(!cancels(&info(8, 4_000), goal, accepted));
    }

    #[test]
    fn the_cancel_requests_goal_is_read_back() {
        let want = info(9, 1_234_567_890);
        let wire = serde_json::json!({ "goal_info": serde_json::to_value(&want).expect("json") });
        let request: CancelGoalRequest = serde_json::from_value(wire).expect("a cancel request");
        let got = cancel_target(&request).expect("readable");
        assert_eq!(got.goal_id, want.goal_id);
        assert_eq!(got.stamp, want.stamp);
    }
}

//! The node's services, answered off the servo thread.
//!
//! - `/walk` (`std_srvs/SetBool`): passed to the servo loop, which answers between two ticks.
//! - `/optimize_gait` (`re_gait_msgs/OptimizeGait`): run on a worker thread by a
//!   [`GaitOptimiser`]; the stream goes on meanwhile. **A request that arrives while one runs is
//!   refused at once as busy** (success false, a message saying so): requests are not queued, so
//!   no caller waits an unknown time for an optimisation it cannot see. With `apply` and a result
//!   fit to stream, the optimiser's [`WalkerChange`] is run on the servo thread before the answer
//!   is sent, so success means the gait is streaming. **The operator's stop wins:** if a
//!   `/walk false` was carried out after the request arrived, the gait is applied but the robot
//!   stays standing (or stops), and the answer's message says so.
//!
//! The action `/optimize_gait` ([`super::action`]) runs its goals on the same worker, so one
//! optimisation runs at a time for the two: a service request while a goal runs is refused as
//! busy, and a goal while anything runs is rejected.

use super::servo::{ServoCommand, WalkerChange};
use crate::gait::WalkState;
use crate::msgs::{OptimizeGaitRequest, OptimizeGaitResponse, SetBoolResponse};
use crate::optim::Observer;
use ros2_client::RmwRequestId;
use ros2_client::action::GoalId;
use ros2_client::dds::rustdds::mio1::Waker;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver, Sender, SyncSender, TryRecvError};
use std::time::{Duration, Instant};

/// How long a service waits for the servo loop to take a command (it takes them between ticks,
/// within microseconds unless a tick is running). The loop drops a command it reaches later.
pub(crate) const SERVO_ANSWER_TIMEOUT: Duration = Duration::from_millis(500);

/// How much longer than the command's deadline the asker waits for the answer: the loop checks
/// the deadline before it starts a command, and a gait change takes a few milliseconds.
const SERVO_ANSWER_GRACE: Duration = Duration::from_millis(200);

/// The result of one optimisation.
pub struct Optimised {
    /// The answer to send (the node may turn success into failure if applying fails).
    pub response: OptimizeGaitResponse,
    /// With `apply` and a feasible result: how to put it on the stream. Ignored without `apply`.
    pub apply: Option<WalkerChange>,
    /// The observer ended the run: `response` is the best so far, and nothing is applied.
    pub stopped: bool,
}

impl Optimised {
    /// An answer with nothing to apply.
    pub fn answer(response: OptimizeGaitResponse) -> Self {
        Optimised {
            response,
            apply: None,
            stopped: false,
        }
    }
}

/// The optimisation behind `/optimize_gait`, supplied by the gait and optimiser modules. Called
/// on the worker thread, one request at a time; it may take seconds. It validates the request's
/// values against its own parameters (the node only rejects non-finite numbers).
pub trait GaitOptimiser: Send + 'static {
    /// Optimise for `request` (0 or false fields: keep the configured value).
    fn optimise(&mut self, request: &OptimizeGaitRequest) -> Optimised;

    /// [`Self::optimise`], reporting every iteration to `observer`, which may end the run (the
    /// action's cancel): the answer is then the best so far with [`Optimised::stopped`] set. By
    /// default the observer is not used (no feedback, no early end).
    fn optimise_observed(
        &mut self,
        request: &OptimizeGaitRequest,
        observer: &mut (dyn Observer + Send),
    ) -> Optimised {
        let _ = observer;
        self.optimise(request)
    }

    /// A check of a request's values that the node runs when the request arrives, before the
    /// busy rule, so that a bad request gets the error that names its field even while an
    /// optimisation runs. `None`: only the node's own finiteness check.
    fn validator(&self) -> Option<Validator> {
        None
    }
}

/// Checks a request's values; the error names the field and the bound.
pub type Validator = Box<dyn Fn(&OptimizeGaitRequest) -> Result<(), String> + Send>;

impl<F> GaitOptimiser for F
where
    F: FnMut(&OptimizeGaitRequest) -> Optimised + Send + 'static,
{
    fn optimise(&mut self, request: &OptimizeGaitRequest) -> Optimised {
        self(request)
    }
}

/// The library's `/optimize_gait` ([`crate::app::service`]): its plan to apply becomes a change of
/// the walker's gait, made on the servo thread.
impl GaitOptimiser for crate::app::service::GaitService {
    fn optimise(&mut self, request: &OptimizeGaitRequest) -> Optimised {
        GaitOptimiser::optimise_observed(self, request, &mut crate::optim::Silent)
    }

    fn optimise_observed(
        &mut self,
        request: &OptimizeGaitRequest,
        observer: &mut (dyn Observer + Send),
    ) -> Optimised {
        let outcome = crate::app::service::GaitService::optimise_observed(self, request, observer);
        let apply = outcome.apply.map(|plan| -> WalkerChange {
            Box::new(move |w, t, walk| w.apply(plan, walk, t).map_err(|e| e.to_string()))
        });
        Optimised {
            response: outcome.response,
            apply,
            stopped: outcome.stopped,
        }
    }

    fn validator(&self) -> Option<Validator> {
        let params = self.shared_params();
        Some(Box::new(move |r| {
            crate::app::service::request_params(&params.get(), r).map(|_| ())
        }))
    }
}

/// Reject non-finite numbers, naming the field.
pub(crate) fn check_finite(r: &OptimizeGaitRequest) -> Result<(), String> {
    for (name, v) in [
        ("step_length", r.step_length),
        ("step_height", r.step_height),
        ("step_period", r.step_period),
        ("zmp_weight", r.zmp_weight),
        ("learning_rate", r.learning_rate),
    ] {
        if !v.is_finite() {
            return Err(format!("{name} = {v} is not a finite number"));
        }
    }
    Ok(())
}

/// Who asked for an optimisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Origin {
    /// A `/optimize_gait` service request.
    Service(RmwRequestId),
    /// A goal of the `/optimize_gait` action.
    Goal(GoalId),
}

/// A finished optimisation, handed back to the node's thread.
pub(crate) struct Done {
    /// Whom to answer.
    pub(crate) origin: Origin,
    /// Whether the caller asked to apply.
    pub(crate) apply: bool,
    /// The servo loop's count of `/walk false` when the request arrived.
    pub(crate) stops_before: u64,
    /// What the optimiser produced.
    pub(crate) outcome: Optimised,
}

struct Job {
    origin: Origin,
    request: OptimizeGaitRequest,
    stops_before: u64,
    /// Sees every iteration and may end the run (a goal's feedback and cancel).
    observer: Option<Box<dyn Observer + Send>>,
}

/// The worker thread and the busy rule.
pub(crate) struct Worker {
    jobs: Sender<Job>,
    done: Receiver<Done>,
    busy_since: Option<Instant>,
    validator: Option<Validator>,
}

impl Worker {
    /// Start the worker; it wakes `waker` whenever a result is ready.
    pub(crate) fn spawn(
        mut optimiser: Box<dyn GaitOptimiser>,
        waker: Arc<Waker>,
    ) -> std::io::Result<Self> {
        let validator = optimiser.validator();
        let (jobs, job_rx) = mpsc::channel::<Job>();
        let (done_tx, done) = mpsc::channel::<Done>();
        std::thread::Builder::new()
            .name("re_gait optimiser".into())
            .spawn(move || {
                for job in job_rx {
                    let apply = job.request.apply;
                    let outcome = run_guarded(optimiser.as_mut(), &job.request, job.observer);
                    if done_tx
                        .send(Done {
                            origin: job.origin,
                            apply,
                            stops_before: job.stops_before,
                            outcome,
                        })
                        .is_err()
                    {
                        return;
                    }
                    // A failed wake only delays the answer to the next poll timeout.
                    let _ = waker.wake();
                }
            })?;
        Ok(Worker {
            jobs,
            done,
            busy_since: None,
            validator,
        })
    }

    /// An optimisation is running.
    pub(crate) fn busy(&self) -> bool {
        self.busy_since.is_some()
    }

    /// Start an optimisation, or say why not (the message of the refusal to send now).
    /// `stops_before` is the servo loop's count of `/walk false` now.
    pub(crate) fn submit(
        &mut self,
        id: RmwRequestId,
        request: OptimizeGaitRequest,
        stops_before: u64,
    ) -> Result<(), String> {
        self.check(&request)?;
        self.idle()?;
        self.start(Job {
            origin: Origin::Service(id),
            request,
            stops_before,
            observer: None,
        })
    }

    /// The checks of a request's values, the node's and the optimiser's; the error names the
    /// field and the bound.
    pub(crate) fn check(&self, request: &OptimizeGaitRequest) -> Result<(), String> {
        check_finite(request)?;
        match &self.validator {
            Some(check) => check(request),
            None => Ok(()),
        }
    }

    /// Nothing runs; else the busy refusal.
    pub(crate) fn idle(&self) -> Result<(), String> {
        match self.busy_since {
            Some(since) => Err(format!(
                "busy: an optimisation has been running for {:.1} s; requests are not queued, \
                 call again when it has finished",
                since.elapsed().as_secs_f64()
            )),
            None => Ok(()),
        }
    }

    /// Start a goal's optimisation (checked and found idle by the caller), `observer` seeing
    /// every iteration.
    pub(crate) fn submit_goal(
        &mut self,
        goal: GoalId,
        request: OptimizeGaitRequest,
        stops_before: u64,
        observer: Box<dyn Observer + Send>,
    ) -> Result<(), String> {
        self.idle()?;
        self.start(Job {
            origin: Origin::Goal(goal),
            request,
            stops_before,
            observer: Some(observer),
        })
    }

    fn start(&mut self, job: Job) -> Result<(), String> {
        self.jobs
            .send(job)
            .map_err(|_| "the optimiser thread has stopped".to_string())?;
        self.busy_since = Some(Instant::now());
        Ok(())
    }

    /// A finished optimisation, if any.
    pub(crate) fn poll(&mut self) -> Option<Done> {
        match self.done.try_recv() {
            Ok(d) => {
                self.busy_since = None;
                Some(d)
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                // The worker is gone; `submit` reports that.
                self.busy_since = None;
                None
            }
        }
    }
}

/// Run the optimiser, watched by `observer` if any; a panic in it becomes a refusal rather than a
/// dead service.
fn run_guarded(
    optimiser: &mut dyn GaitOptimiser,
    request: &OptimizeGaitRequest,
    observer: Option<Box<dyn Observer + Send>>,
) -> Optimised {
    let started = Instant::now();
    let run = || match observer {
        Some(mut o) => optimiser.optimise_observed(request, o.as_mut()),
        None => optimiser.optimise(request),
    };
    match catch_unwind(AssertUnwindSafe(run)) {
        Ok(o) => o,
        Err(p) => {
            let what = super::servo::panic_message(p.as_ref());
            let mut r = OptimizeGaitResponse::refused(format!("the optimiser failed: {what}"));
            r.elapsed = started.elapsed().as_secs_f64();
            Optimised::answer(r)
        }
    }
}

/// The final answer to an optimisation: applies the result first when asked to and fit to.
pub(crate) fn finish(done: Done, servo: &Sender<ServoCommand>) -> OptimizeGaitResponse {
    let mut response = done.outcome.response;
    if !done.apply || !response.success {
        return response;
    }
    let Some(change) = done.outcome.apply else {
        if response.feasible {
            // The optimiser claims success with apply but handed over nothing to stream.
            response.success = false;
            response.message = "the optimiser returned no gait to apply".into();
        }
        return response;
    };
    let (reply, answer) = mpsc::sync_channel(1);
    let deadline = Instant::now() + SERVO_ANSWER_TIMEOUT;
    let outcome = servo
        .send(ServoCommand::Change {
            change,
            stops_before: done.stops_before,
            deadline,
            reply,
        })
        .map_err(|_| "the servo loop has stopped".to_string())
        .and_then(|()| wait_servo(&answer, deadline));
    match outcome.and_then(|r| r) {
        Ok(true) => {}
        Ok(false) => {
            // First, so that a message shortened to fit one datagram keeps it.
            let rest = std::mem::take(&mut response.message);
            response.message = "applied, but standing: /walk false came while it ran (call \
                                /walk true to walk with it)"
                .into();
            if !rest.is_empty() {
                response.message = format!("{}; {rest}", response.message);
            }
        }
        Err(e) => {
            response.success = false;
            response.message = format!("optimised, but not applied: {e}");
        }
    }
    response
}

/// Answer `/walk`.
pub(crate) fn walk(servo: &Sender<ServoCommand>, on: bool) -> SetBoolResponse {
    let (reply, answer): (SyncSender<_>, Receiver<_>) = mpsc::sync_channel(1);
    let deadline = Instant::now() + SERVO_ANSWER_TIMEOUT;
    let sent = servo
        .send(ServoCommand::Walk {
            walk: on,
            deadline,
            reply,
        })
        .map_err(|_| "the servo loop has stopped".to_string());
    match sent.and_then(|()| wait_servo(&answer, deadline)) {
        Ok((Ok(()), state)) => SetBoolResponse {
            success: true,
            message: describe(state).into(),
        },
        Ok((Err(e), _)) => SetBoolResponse {
            success: false,
            message: e,
        },
        Err(e) => SetBoolResponse {
            success: false,
            message: e,
        },
    }
}

/// The loop's answer to a command given `deadline`. Past it (and a grace for the command under
/// way) the loop will not start the command any more, so "did not answer" means not carried out.
pub(crate) fn wait_servo<T>(answer: &Receiver<T>, deadline: Instant) -> Result<T, String> {
    let wait = (deadline + SERVO_ANSWER_GRACE).saturating_duration_since(Instant::now());
    answer.recv_timeout(wait).map_err(|_| {
        format!(
            "the servo loop did not answer within {} ms (not carried out)",
            SERVO_ANSWER_TIMEOUT.as_millis()
        )
    })
}

fn describe(state: WalkState) -> &'static str {
    match state {
        WalkState::Standing => "standing",
        WalkState::Walking => "walking",
        WalkState::Stopping => "stopping at the next double support, then standing",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_fields_are_named() {
        let r = OptimizeGaitRequest {
            step_height: f64::NAN,
            ..Default::default()
        };
        assert!(check_finite(&r).expect_err("NaN").contains("step_height"));
        check_finite(&OptimizeGaitRequest::default()).expect("zeros are fine");
    }

    /// While an optimisation runs, a bad request is refused for its field, not as busy; a valid
    /// one is refused as busy.
    #[test]
    fn a_bad_request_names_its_field_even_while_busy() {
        use crate::app::service::GaitService;
        use ros2_client::dds::rustdds::mio1::{Poll, Token};
        /// The library's service, held until released, so the worker stays busy.
        struct Held {
            service: GaitService,
            release: std::sync::Mutex<Receiver<()>>,
        }
        impl GaitOptimiser for Held {
            fn optimise(&mut self, _: &OptimizeGaitRequest) -> Optimised {
                let _ = self
                    .release
                    .lock()
                    .map(|r| r.recv_timeout(Duration::from_secs(10)));
                Optimised::answer(OptimizeGaitResponse::default())
            }
            fn validator(&self) -> Option<Validator> {
                GaitOptimiser::validator(&self.service)
            }
        }
        let params = crate::app::params::Params::default();
        let ctx = crate::app::pipeline::context_for(&params).expect("the embedded robot");
        let (release_tx, release_rx) = mpsc::channel::<()>();
        let held = Held {
            service: GaitService::new(params, ctx),
            release: std::sync::Mutex::new(release_rx),
        };
        let poll = Poll::new().expect("poll");
        let waker = Arc::new(Waker::new(poll.registry(), Token(9)).expect("waker"));
        let mut worker = Worker::spawn(Box::new(held), waker).expect("worker");
        worker
            .submit(RmwRequestId::default(), OptimizeGaitRequest::default(), 0)
            .expect("the first request starts");
        let bad = OptimizeGaitRequest {
            step_period: 50.0,
            ..Default::default()
        };
        let e = worker
            .submit(RmwRequestId::default(), bad, 0)
            .expect_err("out of bounds");
        assert!(e.starts_with("step_period (gait.step_period_s)"), "{e}");
        let e = worker
            .submit(RmwRequestId::default(), OptimizeGaitRequest::default(), 0)
            .expect_err("busy");
        assert!(e.starts_with("busy"), "{e}");
        release_tx.send(()).expect("release the optimiser");
    }

    #[test]
    fn a_panic_becomes_a_refusal() {
        let mut o = |_: &OptimizeGaitRequest| -> Optimised { panic!("boom") };
        let out = run_guarded(&mut o, &OptimizeGaitRequest::default(), None);
        assert!(!out.response.success);
        assert!(out.response.message.contains("boom"));
    }

    #[test]
    fn success_without_a_change_is_not_claimed_applied() {
        let (tx, _rx) = mpsc::channel();
        let done = Done {
            origin: Origin::Service(RmwRequestId::default()),
            apply: true,
            stops_before: 0,
            outcome: Optimised::answer(OptimizeGaitResponse {
                success: true,
                feasible: true,
                ..Default::default()
            }),
        };
        assert!(!finish(done, &tx).success);
    }
}

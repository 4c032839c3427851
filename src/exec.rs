//! Where the node's work runs. A minimal executor: drive one future to completion on the current
//! thread, parking between wake-ups, optionally giving up at a deadline. Enough for ros2-client's
//! spinner and for a client's one call; no timers or I/O reactor of its own (RustDDS wakes the
//! futures). And [`run_at`]: run heavy work (an optimisation) on a thread lowered to a
//! [`Priority`], so that it only takes the CPU the servo stream, DDS and the subscribers on the
//! same machine leave.

use std::future::Future;
use std::pin::pin;
use std::sync::Arc;
use std::task::{Context, Poll, Wake, Waker};
use std::thread::{self, Thread};
use std::time::Instant;

struct Unpark(Thread);

impl Wake for Unpark {
    fn wake(self: Arc<Self>) {
        self.0.unpark();
    }
    fn wake_by_ref(self: &Arc<Self>) {
        self.0.unpark();
    }
}

/// Run `f` to completion.
pub fn block_on<F: Future>(f: F) -> F::Output {
    let waker = Waker::from(Arc::new(Unpark(thread::current())));
    let mut cx = Context::from_waker(&waker);
    let mut f = pin!(f);
    loop {
        if let Poll::Ready(v) = f.as_mut().poll(&mut cx) {
            return v;
        }
        thread::park();
    }
}

/// Run `f` until it completes (`Some`) or `deadline` passes (`None`).
pub fn block_on_until<F: Future>(f: F, deadline: Instant) -> Option<F::Output> {
    let waker = Waker::from(Arc::new(Unpark(thread::current())));
    let mut cx = Context::from_waker(&waker);
    let mut f = pin!(f);
    loop {
        if let Poll::Ready(v) = f.as_mut().poll(&mut cx) {
            return Some(v);
        }
        let now = Instant::now();
        if now >= deadline {
            return None;
        }
        thread::park_timeout(deadline - now);
    }
}

/// The scheduling of the thread [`run_at`] starts. On Linux, scheduling policy and nice value
/// belong to each thread, and a new thread inherits its creator's: every thread the work starts
/// (the optimiser's evaluation workers) runs at the same priority.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Priority {
    /// The caller's scheduling, unchanged.
    Normal,
    /// Normal scheduling at nice 19, the lowest weight: a nice-0 thread that wants the CPU gets
    /// about 98.5 % of it against one such thread.
    Nice19,
    /// `SCHED_IDLE`: runs only on a CPU that no normally scheduled thread wants, and gives it up
    /// as soon as one wakes.
    Idle,
}

impl Priority {
    /// The environment variable that chooses the node's optimiser priority: `nice`, `idle` or
    /// `normal` (for benches/optimizer_priority.sh, which compares them).
    pub const ENV: &'static str = "RE_GAIT_OPTIMIZER_PRIORITY";

    /// `idle`, `nice` or `normal`; an error names the variable and the values allowed.
    pub fn parse(text: &str) -> Result<Priority, String> {
        match text {
            "idle" => Ok(Priority::Idle),
            "nice" => Ok(Priority::Nice19),
            "normal" => Ok(Priority::Normal),
            other => Err(format!(
                "{} = {other:?}: must be idle, nice or normal",
                Priority::ENV
            )),
        }
    }

    /// Lower the calling thread to this priority. Any thread may lower itself; raising it back
    /// takes privileges, which is why [`run_at`] lowers a thread of its own. Elsewhere than on
    /// Linux the thread keeps its priority.
    pub fn lower_current_thread(self) -> std::io::Result<()> {
        #[cfg(target_os = "linux")]
        {
            let rc = match self {
                Priority::Normal => 0,
                // SAFETY: plain system calls on the calling thread: `who` = 0 and pid 0 name the
                // calling thread on Linux (both are per-thread there), and `param` outlives the
                // call.
                Priority::Nice19 => unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, 19) },
                Priority::Idle => unsafe {
                    let param = libc::sched_param { sched_priority: 0 };
                    libc::sched_setscheduler(0, libc::SCHED_IDLE, &param)
                },
            };
            if rc != 0 {
                return Err(std::io::Error::last_os_error());
            }
        }
        Ok(())
    }
}

/// Run `f` on a new thread named `name`, lowered to `priority`, and wait for its result. The
/// caller keeps its own priority; the threads `f` starts inherit the lowered one. A panic in `f`
/// goes on in the caller. An error: the thread could not be started or lowered (`f` did not run).
pub fn run_at<T: Send>(
    priority: Priority,
    name: &str,
    f: impl FnOnce() -> T + Send,
) -> std::io::Result<T> {
    thread::scope(|scope| {
        let worker =
            thread::Builder::new()
                .name(name.to_string())
                .spawn_scoped(scope, move || {
                    priority.lower_current_thread()?;
                    Ok(f())
                })?;
        worker
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// The calling thread's scheduling policy and nice value.
    fn scheduling() -> (i32, i32) {
        // SAFETY: queries of the calling thread (pid and `who` 0 name it on Linux).
        unsafe {
            (
                libc::sched_getscheduler(0),
                libc::getpriority(libc::PRIO_PROCESS, 0),
            )
        }
    }

    /// The thread `run_at` starts, and a thread that one starts, run at the priority asked for;
    /// the caller keeps its own.
    #[test]
    fn run_at_lowers_its_thread_and_the_threads_it_starts() {
        let before = scheduling();
        for (p, policy, nice) in [
            (Priority::Idle, libc::SCHED_IDLE, None),
            (Priority::Nice19, libc::SCHED_OTHER, Some(19)),
        ] {
            let (own, child) = run_at(p, "lowered", || {
                let child = thread::spawn(scheduling).join().expect("child");
                (scheduling(), child)
            })
            .expect("run_at");
            for (who, (got_policy, got_nice)) in [("own", own), ("child", child)] {
                assert_eq!(got_policy, policy, "{p:?}: {who} thread's policy");
                if let Some(n) = nice {
                    assert_eq!(got_nice, n, "{p:?}: {who} thread's nice value");
                }
            }
        }
        assert_eq!(scheduling(), before, "the caller's scheduling changed");
    }

    #[test]
    fn a_panic_in_the_lowered_thread_reaches_the_caller() {
        let r = std::panic::catch_unwind(|| run_at(Priority::Idle, "lowered", || panic!("boom")));
        let payload = r.expect_err("the panic");
        assert_eq!(payload.downcast_ref::<&str>(), Some(&"boom"));
    }

    #[test]
    fn priority_names_are_parsed_and_others_refused_naming_the_variable() {
        assert_eq!(Priority::parse("idle"), Ok(Priority::Idle));
        assert_eq!(Priority::parse("nice"), Ok(Priority::Nice19));
        assert_eq!(Priority::parse("normal"), Ok(Priority::Normal));
        let e = Priority::parse("fifo").expect_err("unknown");
        assert!(e.contains("RE_GAIT_OPTIMIZER_PRIORITY") && e.contains("idle, nice or normal"));
    }

    #[test]
    fn ready_future_completes() {
        assert_eq!(block_on(async { 7 }), 7);
    }

    #[test]
    fn pending_future_times_out() {
        let t0 = Instant::now();
        let r = block_on_until(std::future::pending::<()>(), t0 + Duration::from_millis(30));
        assert!(r.is_none());
        assert!(t0.elapsed() >= Duration::from_millis(30));
    }
}

//! A minimal executor: drive one future to completion on the current thread, parking between
//! wake-ups, optionally giving up at a deadline. Enough for ros2-client's spinner and for a
//! client's one call; no timers or I/O reactor of its own (RustDDS wakes the futures).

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

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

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

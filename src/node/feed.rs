//! A thread that reads one subscription and hands each message to a callback: the `/clock`
//! readings to the servo loop's command channel, the IMU's readings to the slot the loop reads.
//! It waits on a mio poll of the subscription (and of a waker, to stop it), so a message is
//! passed on as soon as it arrives.

use ros2_client::Subscription;
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token, Waker};
use serde::de::DeserializeOwned;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::Duration;

const MESSAGE: Token = Token(0);
const WAKE: Token = Token(1);

/// How long the feed waits for a message before it looks at its stop flag again.
const POLL_PERIOD: Duration = Duration::from_millis(100);

/// The latest value a feed read and its number, written by the feed's thread and read by the
/// servo loop without waiting: the loop only tries the lock, and a reading it cannot take this
/// tick is taken at the next.
#[derive(Debug)]
pub(crate) struct Latest<T> {
    latest: Mutex<(u64, Option<T>)>,
}

impl<T> Default for Latest<T> {
    fn default() -> Self {
        Latest {
            latest: Mutex::new((0, None)),
        }
    }
}

impl<T: Copy> Latest<T> {
    /// A new value: it replaces the last one and counts.
    pub(crate) fn put(&self, v: T) {
        let mut g = self.latest.lock().unwrap_or_else(PoisonError::into_inner);
        *g = (g.0 + 1, Some(v));
    }

    /// The latest value and its number (none before the first), unless the feed holds the
    /// lock this instant.
    pub(crate) fn try_get(&self) -> Option<(u64, T)> {
        let g = self.latest.try_lock().ok()?;
        g.1.map(|v| (g.0, v))
    }
}

/// The running thread.
pub(crate) struct Feed {
    stop: Arc<AtomicBool>,
    waker: Arc<Waker>,
    handle: JoinHandle<()>,
}

impl Feed {
    /// Read `sub` on a thread named `name`: each message goes to `on_message` (which returns
    /// false when its receiver has gone: the thread then ends), each one that cannot be
    /// decoded is reported to `on_bad`.
    pub(crate) fn spawn<M: DeserializeOwned + Send + 'static>(
        name: &str,
        mut sub: Subscription<M>,
        mut on_message: impl FnMut(M) -> bool + Send + 'static,
        mut on_bad: impl FnMut() + Send + 'static,
    ) -> std::io::Result<Feed> {
        let mut poll = Poll::new()?;
        let waker = Arc::new(Waker::new(poll.registry(), WAKE)?);
        poll.registry()
            .register(&mut sub, MESSAGE, Interest::READABLE)?;
        let stop = Arc::new(AtomicBool::new(false));
        let stopped = Arc::clone(&stop);
        let handle = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || {
                let mut events = Events::with_capacity(4);
                while !stopped.load(Ordering::SeqCst) {
                    // An interrupted or failed poll is retried; the timeout bounds the wait.
                    let _ = poll.poll(&mut events, Some(POLL_PERIOD));
                    loop {
                        match sub.take() {
                            Ok(Some((m, _))) => {
                                if !on_message(m) {
                                    return;
                                }
                            }
                            Ok(None) => break,
                            Err(_) => {
                                on_bad();
                                break;
                            }
                        }
                    }
                }
            })?;
        Ok(Feed {
            stop,
            waker,
            handle,
        })
    }

    /// End the thread and wait for it (within one poll period).
    pub(crate) fn stop(self) {
        self.stop.store(true, Ordering::SeqCst);
        let _ = self.waker.wake();
        let _ = self.handle.join();
    }
}

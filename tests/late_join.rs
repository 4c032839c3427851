//! A subscriber that joins a stream late costs the publishing process no memory in proportion to
//! what was published before it came.
//!
//! RustDDS 0.15.1 gives a reader that matches a *volatile* writer a pending-GAP set with one entry
//! per sequence number the writer ever published (`RtpsReaderProxy::set_pending_gap_up_to`), and a
//! best-effort reader never acknowledges it away: at 1 kHz, millions of entries an hour per topic
//! and subscriber. The node's streams are offered transient-local for that reason
//! ([`re_gait::node::stream_qos`]). This test publishes many samples with that QoS, lets a
//! best-effort reader of another participant join, and counts the bytes the process holds
//! before and after (a counting allocator); with the volatile QoS the growth is several bytes per
//! sample published, which the bound below refuses.

use ros2_client::{Context, ContextOptions, MessageTypeName, Name, NodeName, NodeOptions};
use serde::{Deserialize, Serialize};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicIsize, Ordering};
use std::time::{Duration, Instant};

mod common;

/// Bytes allocated and not yet freed, by the whole process.
static LIVE: AtomicIsize = AtomicIsize::new(0);

struct Counting;

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        LIVE.fetch_add(l.size() as isize, Ordering::Relaxed);
        // SAFETY: forwarded as given.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size() as isize, Ordering::Relaxed);
        // SAFETY: forwarded as given.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        LIVE.fetch_add(new as isize - l.size() as isize, Ordering::Relaxed);
        // SAFETY: forwarded as given.
        unsafe { System.realloc(p, l, new) }
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// A small sample, like a stream message but cheap to send many of.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Sample {
    seq: u64,
    pad: [u8; 16],
}

/// Samples published before the reader joins.
const PUBLISHED: u64 = 300_000;

/// Let the DDS threads settle, then read the live-byte count.
fn live_after(settle: Duration) -> isize {
    std::thread::sleep(settle);
    LIVE.load(Ordering::Relaxed)
}

#[test]
fn a_late_best_effort_subscriber_costs_no_memory_per_sample_published_before_it() {
    common::with_timeout(Duration::from_secs(300), || {
        let domain = common::free_domain(common::NODE_DOMAINS);
        let open = |name: &str| {
            let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).expect("ctx");
            let node = ctx
                .new_node(NodeName::new("/", name).expect("name"), NodeOptions::new())
                .expect("node");
            (ctx, node)
        };
        let ty = MessageTypeName::new("re_gait_test", "Sample");
        let name = Name::new("/", "late_join").expect("topic name");
        let qos = re_gait::node::stream_qos(false);

        let (_pctx, mut pnode) = open("publisher");
        let ptopic = pnode.create_topic(&name, ty.clone(), &qos).expect("topic");
        let publisher = pnode
            .create_publisher::<Sample>(&ptopic, None)
            .expect("publisher");
        // The subscriber's participant exists (and is discovered) before the samples go out;
        // only its reader comes late.
        let (_sctx, mut snode) = open("subscriber");
        std::thread::sleep(Duration::from_secs(2));
        for seq in 0..PUBLISHED {
            // Best-effort with no reader: a refused write is only a lost sample.
            let _ = publisher.publish(Sample { seq, pad: [0; 16] });
        }
        let before = live_after(Duration::from_secs(1));

        let stopic = snode.create_topic(&name, ty, &qos).expect("topic");
        let reader_qos = ros2_client::QosProfile::subscription_default()
            .reliability_best_effort()
            .durability(ros2_client::qos::Durability::Volatile);
        let subscription = snode
            .create_subscription::<Sample>(&stopic, Some(reader_qos))
            .expect("subscription");
        // Matched once a sample published after the join arrives.
        let start = Instant::now();
        let mut seq = PUBLISHED;
        let got = loop {
            let _ = publisher.publish(Sample { seq, pad: [0; 16] });
            seq += 1;
            if let Ok(Some((s, _))) = subscription.take() {
                break s;
            }
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "the late reader never received a sample"
            );
            std::thread::sleep(Duration::from_millis(5));
        };
        assert!(
            got.seq >= PUBLISHED,
            "an old sample reached the late reader: {got:?}"
        );
        while subscription.take().ok().flatten().is_some() {}
        let after = live_after(Duration::from_secs(1));

        let growth = after - before;
        // The reader's own state is a few hundred KiB at most; one byte per sample published
        // before it (300 KB) is already less than the pending-GAP set costs.
        let bound = PUBLISHED as isize;
        println!(
            "live bytes: {before} before the join, {after} after: {growth} ({:.2} per sample \
             published before)",
            growth as f64 / PUBLISHED as f64
        );
        assert!(
            growth < bound,
            "joining cost {growth} bytes, over {bound} ({PUBLISHED} samples published before)"
        );
    });
}

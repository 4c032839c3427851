//! `replay --loop` in bounded memory: the library's player ([`re_gait::bag::play::play`], what
//! `re-gait replay` runs with DDS publishers as its sink) plays a small bag hundreds of times
//! into a counting sink while this test binary's allocator counts the live heap bytes; the heap
//! at the start of the last passes may not exceed the heap at the start of the first ones by
//! more than a bound far below what one value kept per message would add. One test in this
//! binary, so no other test's allocations are counted. No peers needed.

#![cfg(feature = "bags")]

mod common;

use common::TempDir;
use re_gait::bag::Bag;
use re_gait::bag::play::{PlayOptions, play};
use std::alloc::{GlobalAlloc, Layout, System};
use std::collections::BTreeMap;
use std::fs;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::time::Duration;

/// The system allocator, counting the bytes live.
struct Counting;

static LIVE: AtomicI64 = AtomicI64::new(0);

// SAFETY: every call is passed to the system allocator unchanged; only a counter is added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LIVE.fetch_add(layout.size() as i64, Ordering::Relaxed);
        // SAFETY: the caller's layout, as GlobalAlloc::alloc requires.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        LIVE.fetch_add(layout.size() as i64, Ordering::Relaxed);
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size() as i64, Ordering::Relaxed);
        // SAFETY: `ptr` came from this allocator with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LIVE.fetch_add(new_size as i64 - layout.size() as i64, Ordering::Relaxed);
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

const TOPIC: &str = "/chatter";
const TYPE: &str = "std_msgs/msg/String";
/// Messages in the bag.
const MESSAGES: u64 = 500;

/// A one-chunk MCAP bag of [`MESSAGES`] 16-byte messages 1 ms apart, in `dir`.
fn small_bag(dir: &Path) {
    fs::create_dir_all(dir).expect("bag dir");
    let file = fs::File::create(dir.join("loop_0.mcap")).expect("mcap file");
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .create(std::io::BufWriter::new(file))
        .expect("writer");
    let schema = w
        .add_schema(TYPE, "ros2msg", b"string data")
        .expect("schema");
    let channel = w
        .add_channel(schema, TOPIC, "cdr", &BTreeMap::new())
        .expect("channel");
    for seq in 1..=MESSAGES as u32 {
        // CDR of a std_msgs/String "m" plus padding: header, length 2, 'm', NUL, 8 bytes.
        let mut data = vec![0, 1, 0, 0, 2, 0, 0, 0, b'm', 0];
        data.extend([0u8; 6]);
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: seq,
                log_time: 1_000_000_000 + u64::from(seq) * 1_000_000,
                publish_time: 0,
            },
            &data,
        )
        .expect("message");
    }
    w.finish().expect("finish");
    drop(w);
    let yaml = format!(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
         relative_file_paths:\n    - loop_0.mcap\n  duration:\n    nanoseconds: 0\n  \
         starting_time:\n    nanoseconds_since_epoch: 0\n  message_count: {MESSAGES}\n  \
         topics_with_message_count:\n    - topic_metadata:\n        name: {TOPIC}\n        \
         type: {TYPE}\n        serialization_format: cdr\n        offered_qos_profiles: ''\n      \
         message_count: {MESSAGES}\n"
    );
    fs::write(dir.join("metadata.yaml"), yaml).expect("metadata.yaml");
}

/// Passes played.
const PASSES: u64 = 400;
/// The most the live heap may grow from the first passes to the last ones. One `f64` kept per
/// message would add at least 8 x 500 x 380 bytes (1.5 MB) over those passes; the read-ahead
/// (up to 4096 queued messages) and one pass's reader state, which come and go, stay far below.
const BOUND: i64 = 256 << 10;

#[test]
fn looping_a_bag_hundreds_of_times_does_not_grow_the_heap() {
    let dir = TempDir::new("loop");
    let bag_dir = dir.join("loop");
    small_bag(&bag_dir);
    let bag = Bag::open(&bag_dir).expect("open");
    let opts = PlayOptions {
        rate: 1000.0,
        repeat: true,
        topics: Vec::new(),
        spin: Duration::ZERO,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let stopper = Arc::clone(&stop);
    // The live heap at the first message of each pass.
    let mut at_pass_start: Vec<i64> = Vec::with_capacity(PASSES as usize + 1);
    let mut seen = 0u64;
    let report = play(bag, &opts, stop, |topic, data| {
        assert_eq!(topic, 0);
        assert_eq!(data.len(), 16);
        if seen.is_multiple_of(MESSAGES) {
            at_pass_start.push(LIVE.load(Ordering::Relaxed));
        }
        seen += 1;
        if seen == PASSES * MESSAGES {
            stopper.store(true, Ordering::Relaxed);
        }
        drop(data);
        true
    })
    .expect("play");
    assert_eq!(
        report.published,
        vec![(TOPIC.to_string(), PASSES * MESSAGES)]
    );
    assert_eq!(report.failed, 0);
    assert!(report.passes >= PASSES - 1, "{} passes", report.passes);
    let window = |r: std::ops::Range<usize>| at_pass_start[r].iter().copied().max().unwrap_or(0);
    let first = window(5..15);
    let last = window(PASSES as usize - 10..PASSES as usize);
    eprintln!(
        "live heap at the start of passes 5-15: at most {first} B; of passes {}-{PASSES}: at \
         most {last} B; growth {} B (bound {BOUND} B)",
        PASSES - 10,
        last - first
    );
    assert!(
        last - first < BOUND,
        "the heap grew by {} B over {} passes of {MESSAGES} messages (from {first} B to {last} \
         B): something is kept per message or per pass",
        last - first,
        PASSES - 15
    );
}

#!/usr/bin/env bash
# The soak (issue 10): the node at 1 kHz, recording, walking the whole time under a stream of bad
# input, for minutes. Not a test: run it by hand (its 60 s version runs in CI, tests/soak.rs).
#
#   bash benches/soak.sh [--duration S] [--bin PATH] [--lookahead N] [--gait-every S]
#                        [--victim-period S] [--keep]
#
# --duration   length of the run, s (default 600)
# --bin        the re-gait binary (default: `cargo build --release`, then target/release/re-gait)
# --lookahead  node.lookahead_points (default: the node's default)
# --gait-every s between the gaits applied (default 60, or half the run if that is shorter)
# --victim-period  s between the restarts of the stopped-and-killed subscriber (default 30;
#              0: no such subscriber, to tell its effect from the rest)
# --keep       keep the work directory (it is always kept when a figure fails)
#
# On a free ROS_DOMAIN_ID, with Cyclone DDS on loopback (tests/peers/cyclone_lo.xml) for the
# peers, in the venv of tests/peers/setup_venv.sh (RE_GAIT_PYTHON if set):
#
# 1. the main subscriber (tests/peers/soak_listen.py) starts first, and takes /joint_trajectory,
#    /zmp and /diagnostics, reliable, until the node has exited;
# 2. the node starts: `re-gait node --params FILE --record DIR`, servo_rate_hz 1000,
#    service_mapping cyclone;
# 3. the driver (tests/peers/soak_drive.py) applies a gait at once (/optimize_gait, 5 iterations,
#    seed 1) and a new one (seeds 2, 3, ...) every --gait-every s, sends 1,000 bad requests spread
#    over the run (values out of bounds or not finite, and one in ten malformed: cut short or the
#    header alone), and runs a second, reliable subscriber that it stops (SIGSTOP) 5 s after it
#    starts, continues 10 s later and kills (SIGKILL) and restarts every 30 s;
# 4. the node's RSS is read 10 s after it starts and at the end (/proc/PID/status);
# 5. the node gets SIGINT (a controlled stop: it must exit 0); rosbags reads the bag back
#    (tests/peers/bag_read.py).
#
# Then tests/peers/soak_summary.py prints one block of figures and the script exits non-zero if one
# that must hold fails: a setpoint outside the URDF limits, a per-tick change over the velocity
# limit, the bag's /joint_trajectory messages not those the subscriber received (from its first
# stamp on), a node exit status other than 0, a bad request not refused (or a malformed one not
# dropped and logged), or no walk.
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD"

duration=600
bin=""
lookahead=""
gait_every=""
victim_period=30
keep=""
usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; }
while [[ $# -gt 0 ]]; do
    case "$1" in
        --duration) duration="${2:?--duration needs a value}"; shift 2 ;;
        --bin) bin="${2:?--bin needs a value}"; shift 2 ;;
        --lookahead) lookahead="${2:?--lookahead needs a value}"; shift 2 ;;
        --gait-every) gait_every="${2:?--gait-every needs a value}"; shift 2 ;;
        --victim-period) victim_period="${2:?--victim-period needs a value}"; shift 2 ;;
        --keep) keep=1; shift ;;
        -h | --help) usage; exit 0 ;;
        *) echo "soak.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
    esac
done
if ! [[ "$duration" =~ ^[0-9]+$ ]] || ((duration < 20)); then
    echo "soak.sh: --duration must be a whole number of seconds, at least 20 (got '$duration')" >&2
    exit 2
fi
if [[ -n "$lookahead" ]] && ! [[ "$lookahead" =~ ^[0-9]+$ ]]; then
    echo "soak.sh: --lookahead must be a whole number (got '$lookahead')" >&2
    exit 2
fi
for v in "$gait_every" "$victim_period"; do
    if [[ -n "$v" ]] && ! [[ "$v" =~ ^[0-9]+$ ]]; then
        echo "soak.sh: --gait-every and --victim-period take whole seconds (got '$v')" >&2
        exit 2
    fi
done
if [[ -z "$gait_every" ]]; then
    gait_every=60
    ((duration >= 120)) || gait_every=$((duration / 2))
elif ((gait_every < 1)); then
    echo "soak.sh: --gait-every must be at least 1 s" >&2
    exit 2
fi
if [[ -z "$bin" ]]; then
    cargo build --release --quiet
    bin="${CARGO_TARGET_DIR:-target}/release/re-gait"
fi
[[ -x "$bin" ]] || { echo "soak.sh: no executable at $bin" >&2; exit 2; }
py="${RE_GAIT_PYTHON:-}"
[[ -n "$py" ]] || py="$(bash tests/peers/setup_venv.sh | tail -n 1)"
export CYCLONEDDS_URI="file://$root/tests/peers/cyclone_lo.xml"
rate=1000

work="$(mktemp -d "${TMPDIR:-/tmp}/re_gait_soak.XXXXXX")"
pids=()
cleanup() {
    local p
    for p in "${pids[@]}"; do
        kill -KILL "$p" 2>/dev/null || true
    done
}
trap cleanup EXIT
trap 'echo "soak.sh: interrupted; work directory $work" >&2; exit 130' INT TERM
say() { echo "soak: $*" >&2; }

# A domain of its own, away from the tests' (1..200), whose participant-0 ports are free.
domain="$("$py" - <<'PY'
import random, socket
for d in random.sample(range(201, 233), 32):
    base = 7400 + 250 * d
    try:
        for port in (base + 10, base + 11):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("0.0.0.0", port))
            s.close()
    except OSError:
        continue
    print(d)
    break
PY
)"
[[ -n "$domain" ]] || { echo "soak.sh: no free ROS_DOMAIN_ID in 201..232" >&2; exit 1; }

{
    echo "re_gait:"
    echo "  ros__parameters:"
    echo "    node:"
    echo "      servo_rate_hz: $rate"
    echo "      service_mapping: cyclone"
    [[ -z "$lookahead" ]] || echo "      lookahead_points: $lookahead"
} >"$work/params.yaml"
say "work directory $work, ROS_DOMAIN_ID $domain, $duration s, binary $bin"

# Wait up to $2 s for pid $1 to end; its exit status (or 255 if it is still running).
wait_for() {
    local pid="$1" limit="$2" i code
    for ((i = 0; i < limit * 10; i++)); do
        kill -0 "$pid" 2>/dev/null || break
        sleep 0.1
    done
    if kill -0 "$pid" 2>/dev/null; then
        return 255
    fi
    code=0
    wait "$pid" || code=$?
    return "$code"
}
rss() { awk -v k="$2:" '$1 == k { print $2 }' "/proc/$1/status" 2>/dev/null || true; }

# The node offers the streams as node.stream_reliability `auto` does: reliable up to 273 Hz,
# best-effort above (StreamReliability in src/app/params.rs). The subscribers ask for the same, and
# a best-effort subscriber may lose a message (the summary then wants 99 %, not all).
if ((rate > 273)); then export SOAK_BEST_EFFORT=1; else unset SOAK_BEST_EFFORT; fi

# 1. The main subscriber, before the node.
"$py" tests/peers/soak_listen.py --domain "$domain" --urdf urdf/robo_erectus.urdf --rate "$rate" \
    --out "$work/listen.json" --stamps "$work/received" --ready "$work/ready" \
    >"$work/listen.out" 2>"$work/listen.err" &
listener=$!
pids+=("$listener")
for ((i = 0; i < 300; i++)); do
    [[ -f "$work/ready" ]] && break
    kill -0 "$listener" 2>/dev/null || break
    sleep 0.1
done
[[ -f "$work/ready" ]] || { say "the subscriber did not start:"; cat "$work/listen.err" >&2; exit 1; }

# 2. The node.
env -u RMW_IMPLEMENTATION ROS_DOMAIN_ID="$domain" XDG_CACHE_HOME="$work/cache" \
    "$bin" node --params "$work/params.yaml" --record "$work/bag" \
    >"$work/node.out" 2>"$work/node.err" &
node=$!
pids+=("$node")
started=$SECONDS
sleep 2
if ! kill -0 "$node" 2>/dev/null; then
    code=0
    wait "$node" || code=$?
    say "the node exited at start ($code):"
    cat "$work/node.err" >&2
    exit 1
fi

# 3. The driver.
"$py" tests/peers/soak_drive.py --domain "$domain" --duration "$duration" \
    --gait-every "$gait_every" --victim-period "$victim_period" --out "$work/drive.json" >"$work/drive.out" 2>"$work/drive.err" &
driver=$!
pids+=("$driver")

# 4. The node's memory after 10 s, and every 10 s for the record.
sleep $((10 - (SECONDS - started) > 0 ? 10 - (SECONDS - started) : 0))
rss_start="$(rss "$node" VmRSS)"
(
    while kill -0 "$node" 2>/dev/null; do
        echo "$((SECONDS - started)) $(rss "$node" VmRSS)"
        sleep 10
    done
) >"$work/rss.log" &
pids+=($!)
say "node RSS at 10 s: ${rss_start:-?} KiB; running for $duration s"
code=0
wait "$driver" || code=$?
if ((code != 0)); then
    say "the driver failed ($code):"
    cat "$work/drive.out" "$work/drive.err" >&2
    exit 1
fi
rss_end="$(rss "$node" VmRSS)"
hwm="$(rss "$node" VmHWM)"

# 5. A controlled stop, then the bag.
node_exit=0
if kill -0 "$node" 2>/dev/null; then
    kill -INT "$node"
    wait_for "$node" 20 || node_exit=$?
    if ((node_exit == 255)); then
        say "the node is still running 20 s after SIGINT; killing it"
        kill -KILL "$node" 2>/dev/null || true
    fi
else
    say "the node had exited before the end of the run"
    wait "$node" || node_exit=$?
fi
sleep 0.5
kill -TERM "$listener" 2>/dev/null || true
if ! wait_for "$listener" 60; then
    say "the subscriber failed:"
    cat "$work/listen.err" >&2
    exit 1
fi
say "reading the bag back with rosbags"
"$py" tests/peers/bag_read.py "$work/bag" >"$work/bag.json" 2>"$work/bag.err" || true
[[ -s "$work/bag.json" ]] || echo '{"error": "bag_read.py printed nothing"}' >"$work/bag.json"

status=0
"$py" tests/peers/soak_summary.py --listen "$work/listen.json" --stamps "$work/received" \
    --drive "$work/drive.json" --bag "$work/bag.json" --node-log "$work/node.err" \
    --node-exit "$node_exit" --rss-start-kib "${rss_start:-0}" --rss-end-kib "${rss_end:-0}" \
    --hwm-kib "${hwm:-0}" --rss-log "$work/rss.log" --duration "$duration" --rate "$rate" \
    --lookahead "${lookahead:-default}" --bin "$bin" --json "$work/summary.json" || status=$?
if ((status != 0)) || [[ -n "$keep" ]]; then
    say "work directory kept: $work"
else
    rm -rf "$work"
fi
exit "$status"

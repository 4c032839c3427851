#!/usr/bin/env bash
# CPU cost of recording: runs the node at 1 kHz twice over the same window, without and with
# --record, and reads its CPU time (utime + stime, /proc/PID/stat fields 14 and 15) over that
# window after a warm-up. Prints both as % of one core, the difference (the recorder's cost,
# the issue's bound is 5 % of a core) and the ratio.
#
#   benches/record_cpu.sh                 # builds the release binary first
#   RE_GAIT_BIN=path/to/re-gait SECONDS_PER_RUN=20 benches/record_cpu.sh
set -euo pipefail
cd "$(dirname "$0")/.."

bin="${RE_GAIT_BIN:-}"
if [[ -z "$bin" ]]; then
    cargo build --release --quiet
    bin="target/release/re-gait"
fi
window="${SECONDS_PER_RUN:-10}"
warmup=2
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cat >"$work/params.yaml" <<YAML
re_gait:
  ros__parameters:
    node:
      servo_rate_hz: 1000
      servo_priority: 0
YAML
tck="$(getconf CLK_TCK)"

cpu_ticks() { # utime + stime of PID, in clock ticks
    # The command name (field 2) may hold spaces: cut after its closing parenthesis.
    local rest
    rest="$(sed 's/^.*) //' "/proc/$1/stat")"
    awk '{ print $12 + $13 }' <<<"$rest"
}

run() { # $1: label, rest: extra node arguments; prints % of a core
    local label="$1"; shift
    ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( RANDOM % 50 + 180 ))}" \
        XDG_CACHE_HOME="$work/cache" "$bin" node --params "$work/params.yaml" "$@" >"$work/$label.log" 2>&1 &
    local pid=$!
    sleep "$warmup"
    local t0 c0 t1 c1
    t0="$(date +%s.%N)"; c0="$(cpu_ticks "$pid")"
    sleep "$window"
    t1="$(date +%s.%N)"; c1="$(cpu_ticks "$pid")"
    kill -INT "$pid"; wait "$pid" || true
    awk -v c0="$c0" -v c1="$c1" -v t0="$t0" -v t1="$t1" -v tck="$tck" \
        'BEGIN { printf "%.2f\n", 100 * (c1 - c0) / tck / (t1 - t0) }'
}

plain="$(run plain)"
recorded="$(run record --record "$work/bag")"
grep -h "closed" "$work/record.log" | sed 's/^/record: /' >&2 || true
awk -v p="$plain" -v r="$recorded" -v w="$window" 'BEGIN {
    printf "node at 1 kHz over %d s: %.2f %% of a core without --record, %.2f %% with\n", w, p, r
    printf "recording costs %.2f %% of a core (bound: 5 %%); ratio with/without %.3f\n", r - p, (p > 0 ? r / p : 0)
}'

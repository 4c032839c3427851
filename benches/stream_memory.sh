#!/usr/bin/env bash
# Memory (and CPU) of the node standing with nobody listening: what its reliable, transient-local
# writers keep while no reliable reader acknowledges. Starts `re-gait node` on a domain of its
# own (no subscriber, no peer), reads its RSS (/proc/PID/status VmRSS) every STEP seconds for
# SECONDS_PER_RUN seconds, and its CPU time (utime + stime) over the last half of the run, after
# the writers' caches have filled. With BEFORE_BIN set, the same run with that binary first, for
# a side-by-side ratio in one run.
#
#   bash benches/stream_memory.sh                       # 100 Hz, 4 look-ahead points, 120 s
#   BEFORE_BIN=/tmp/re-gait-old bash benches/stream_memory.sh
#   RATE=100 LOOKAHEAD=100 SECONDS_PER_RUN=60 bash benches/stream_memory.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${RE_GAIT_BIN:-}"
if [[ -z "$bin" ]]; then
    cargo build --release --quiet
    bin="target/release/re-gait"
fi
rate="${RATE:-100}"
lookahead="${LOOKAHEAD:-4}"
duration="${SECONDS_PER_RUN:-120}"
step="${STEP:-10}"
tck="$(getconf CLK_TCK)"
runs=()
[[ -z "${BEFORE_BIN:-}" ]] || runs+=("before $BEFORE_BIN")
runs+=("now $bin")
rss() { awk '$1 == "VmRSS:" { print $2 }' "/proc/$1/status" 2>/dev/null || echo 0; }
summary=()
for run in "${runs[@]}"; do
    read -r label bin <<<"$run"
    work="$(mktemp -d)"
    cat >"$work/params.yaml" <<YAML
re_gait:
  ros__parameters:
    node:
      servo_rate_hz: $rate
      servo_priority: 0
      lookahead_points: $lookahead
YAML
    export ROS_DOMAIN_ID=$((40 + RANDOM % 50))
    XDG_CACHE_HOME="$work/cache" "$bin" node --params "$work/params.yaml" >"$work/node.log" 2>&1 &
    pid=$!
    ticks() { awk '{print $14 + $15}' "/proc/$pid/stat"; }
    line="$label:"
    half=$((duration / 2))
    a=""
    for ((t = step; t <= duration; t += step)); do
        sleep "$step"
        kill -0 "$pid" 2>/dev/null || { echo "$label: the node exited"; cat "$work/node.log"; exit 1; }
        line+=" ${t}s $(( $(rss "$pid") / 1024 ))MB"
        if [[ -z "$a" && $t -ge $half ]]; then a=$(ticks); ta=$t; fi
    done
    b=$(ticks)
    cpu=$(awk -v d=$((b - a)) -v t="$tck" -v w=$((duration - ta)) 'BEGIN { printf "%.2f", 100 * d / t / w }')
    end_mb=$(( $(rss "$pid") / 1024 ))
    kill -INT "$pid"
    wait "$pid" 2>/dev/null || true
    echo "$line"
    echo "$label ($bin): RSS at ${duration} s ${end_mb} MB; CPU over ${ta}-${duration} s ${cpu} % of a core"
    summary+=("$label $end_mb $cpu")
    rm -rf "$work"
done
if [[ ${#summary[@]} -eq 2 ]]; then
    read -r _ mb0 cpu0 <<<"${summary[0]}"
    read -r _ mb1 cpu1 <<<"${summary[1]}"
    awk -v a="$mb0" -v b="$mb1" -v c="$cpu0" -v d="$cpu1" -v r="$rate" -v l="$lookahead" 'BEGIN {
        printf "%s Hz, %s look-ahead points: RSS now/before %.2f, CPU now/before %.2f\n", r, l, b / a, (c > 0 ? d / c : 0) }'
fi

#!/usr/bin/env bash
# CPU of the node standing and walking, at the servo rates given (default 100 and 1000 Hz): starts
# `re-gait node`, reads its CPU time (utime + stime, /proc/PID/stat fields 14 and 15) over a window
# while it stands, asks it for the default gait (`re-gait call optimize --seed SEED --apply`,
# SEED=3: the seed 1 and 2 optima are refused at 1 kHz, their commands moving a knee faster than
# its velocity limit), makes it walk (`re-gait call walk true`), reads the CPU time over the same
# window while it walks, and checks that it still walks at the end (`re-gait call walk false`
# answers `stopping`; a walk the guard stopped would answer `standing`, and its figure says so).
# The optimisation itself runs between the two windows and is not counted. With BEFORE_BIN set,
# each rate is measured with that binary too, right before this one, for a side-by-side ratio.
#
#   bash benches/walk_cpu.sh                 # 100 and 1000 Hz, 8 s windows
#   SECONDS_PER_RUN=20 bash benches/walk_cpu.sh 100
#   BEFORE_BIN=/tmp/re-gait-old SECONDS_PER_RUN=20 bash benches/walk_cpu.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${RE_GAIT_BIN:-}"
if [[ -z "$bin" ]]; then
    cargo build --release --quiet
    bin="target/release/re-gait"
fi
window="${SECONDS_PER_RUN:-8}"
rates=("$@")
[[ ${#rates[@]} -gt 0 ]] || rates=(100 1000)
tck="$(getconf CLK_TCK)"
runs=()
for rate in "${rates[@]}"; do
    [[ -z "${BEFORE_BIN:-}" ]] || runs+=("$rate before $BEFORE_BIN")
    runs+=("$rate now $bin")
done
for run in "${runs[@]}"; do
    read -r rate label bin <<<"$run"
    work="$(mktemp -d)"
    cat >"$work/params.yaml" <<YAML
re_gait:
  ros__parameters:
    node:
      servo_rate_hz: $rate
      servo_priority: 0
YAML
    # A domain of its own, so other nodes on the machine do not answer.
    export ROS_DOMAIN_ID=$((40 + RANDOM % 50))
    XDG_CACHE_HOME="$work/cache" "$bin" node --params "$work/params.yaml" >"$work/node.log" 2>&1 &
    pid=$!
    ticks() { awk '{print $14 + $15}' "/proc/$pid/stat"; }
    sleep 3
    a=$(ticks); sleep "$window"; b=$(ticks)
    stand=$(awk -v d=$((b - a)) -v t="$tck" -v w="$window" 'BEGIN { printf "%.2f", 100 * d / t / w }')
    "$bin" call optimize --seed "${SEED:-3}" --apply >"$work/optimize.log" 2>&1
    "$bin" call walk true >"$work/walk.log" 2>&1
    sleep 3
    a=$(ticks); sleep "$window"; b=$(ticks)
    walk=$(awk -v d=$((b - a)) -v t="$tck" -v w="$window" 'BEGIN { printf "%.2f", 100 * d / t / w }')
    if ! "$bin" call walk false 2>&1 | grep -q stopping; then
        walk="$walk (NOT WALKING at the end: $(grep -m1 message "$work/optimize.log"))"
    fi
    kill -INT "$pid"
    wait "$pid" 2>/dev/null || true
    echo "$rate Hz, $label ($bin): standing $stand % of a core, walking $walk % (walk: $(tail -n 1 "$work/walk.log"))"
    rm -rf "$work"
done

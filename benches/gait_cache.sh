#!/usr/bin/env bash
# How fast /optimize_gait answers from the gait cache, against the optimisation it saves, in one
# run: starts `re-gait node` (release build) with a fresh cache, asks for the default gait cold
# (`re-gait call optimize --seed S`), then the same request ROUNDS more times (answered from the
# cache), then a warm start with 2 iterations. Prints the answers' own `elapsed` (the node's time
# for the answer, without the client's discovery) and the client's round trip, per call, and the
# ratio of the cold answer's time to the median cached one.
#
#   bash benches/gait_cache.sh                 # seed 1, 5 cached rounds
#   ROUNDS=10 SEED=7 bash benches/gait_cache.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${RE_GAIT_BIN:-}"
if [[ -z "$bin" ]]; then
    cargo build --release --quiet
    bin="target/release/re-gait"
fi
rounds="${ROUNDS:-5}"
seed="${SEED:-1}"
work="$(mktemp -d)"
trap 'kill -INT "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT
export ROS_DOMAIN_ID=$((40 + RANDOM % 50))
XDG_CACHE_HOME="$work/cache" "$bin" node >"$work/node.log" 2>&1 &
pid=$!
sleep 2
call() {
    local label="$1"
    shift
    local t0 t1
    t0=$(date +%s.%N)
    "$bin" call optimize "$@" >"$work/answer.yaml"
    t1=$(date +%s.%N)
    local elapsed cached from cost
    elapsed=$(awk '/^elapsed:/ {print $2}' "$work/answer.yaml")
    cached=$(awk '/^cached:/ {print $2}' "$work/answer.yaml")
    from=$(awk -F': ' '/^started_from:/ {print $2}' "$work/answer.yaml")
    cost=$(awk '/^cost:/ {print $2}' "$work/answer.yaml")
    printf '%-8s elapsed %9.4f s  round trip %7.3f s  cached %-5s cost %s  from %s\n' \
        "$label" "$elapsed" "$(echo "$t1 - $t0" | bc)" "$cached" "$cost" "$from"
    echo "$label $elapsed" >>"$work/times"
}
call cold --seed "$seed"
for k in $(seq 1 "$rounds"); do call "cached$k" --seed "$seed"; done
call warm --start warm --seed $((seed + 1)) --iterations 2
cold=$(awk '$1 == "cold" {print $2}' "$work/times")
median=$(awk '$1 ~ /^cached/ {print $2}' "$work/times" | sort -g | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}')
echo "cold $cold s, median cached $median s: ratio $(echo "scale=1; $cold / $median" | bc)"

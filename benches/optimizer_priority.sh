#!/usr/bin/env bash
# The optimiser's priority against the stream: starts `re-gait node` at 100 Hz with the optimiser
# at each priority (RE_GAIT_OPTIMIZER_PRIORITY = normal, nice, idle), subscribes on the same
# machine with a Cyclone DDS participant (tests/peers/dds_gaps.py), records 2 s, calls
# /optimize_gait (the configured run, seed 1) and records until the answer. Prints, per run, the
# longest arrival gap of /joint_trajectory during the optimisation as a ratio to the 10 ms period,
# with the same for the 2 s before, the stamps' longest gap (the node's own timing) and how late
# a normal and a SCHED_FIFO sleeper woke in the same window (the machine's own share).
#
#   bash benches/optimizer_priority.sh              # 2 rounds of normal, nice, idle
#   ROUNDS=3 bash benches/optimizer_priority.sh idle nice
#   SERVO_PRIORITY=0 bash benches/optimizer_priority.sh   # the servo thread without SCHED_FIFO
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
target_dir="${CARGO_TARGET_DIR:-$root/target}"
py="${RE_GAIT_PYTHON:-}"
[[ -n "$py" ]] || py="$(tests/peers/setup_venv.sh | tail -n1)"
bin="${RE_GAIT_BIN:-}"
if [[ -z "$bin" ]]; then
    cargo build --release --quiet
    bin="$target_dir/release/re-gait"
fi
policies=("$@")
[[ ${#policies[@]} -gt 0 ]] || policies=(normal nice idle)
rounds="${ROUNDS:-2}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cat >"$work/params.yaml" <<YAML
re_gait:
  ros__parameters:
    node:
      servo_rate_hz: 100
      servo_priority: ${SERVO_PRIORITY:-50}
      service_mapping: cyclone
YAML
export CYCLONEDDS_URI="file://$root/tests/peers/cyclone_lo.xml"
echo "re-gait $(git rev-parse --short HEAD) $(date -u +%F), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), servo_priority ${SERVO_PRIORITY:-50}"
printf '%-7s %7s %8s %8s %5s %7s %7s %7s %7s %6s\n' policy "optim s" "gap max" "gap p99" ">3T" before stamps plain ">2T" fifo
for round in $(seq "$rounds"); do
    for policy in "${policies[@]}"; do
        # A domain of its own, so other nodes on the machine do not answer.
        domain=$((120 + RANDOM % 100))
        ROS_DOMAIN_ID=$domain RE_GAIT_OPTIMIZER_PRIORITY=$policy \
            XDG_CACHE_HOME="$work/cache" "$bin" node --params "$work/params.yaml" >"$work/node.log" 2>&1 &
        node=$!
        if ! "$py" tests/peers/dds_gaps.py --domain "$domain" --request '{"seed": 1}' \
            >"$work/gaps.json" 2>"$work/gaps.err"; then
            echo "$policy: dds_gaps.py failed: $(cat "$work/gaps.json" "$work/gaps.err")" >&2
        fi
        kill -INT "$node"
        wait "$node" 2>/dev/null || true
        "$py" - "$policy" "$work/gaps.json" "$work/runs.jsonl" <<'PY'
import json, sys
policy, path, runs = sys.argv[1], sys.argv[2], sys.argv[3]
d = json.load(open(path))
with open(runs, "a") as f:
    f.write(json.dumps({"policy": policy, **d}) + "\n")
if "error" in d:
    print(f"{policy:7} error: {d['error']}")
    sys.exit(0)
o, b = d["optimising"], d["before"]
r = lambda s, k="max": f"{s[k] / 10:.2f}" if s else "-"
print(f"{policy:7} {o['seconds']:7.1f} {r(o['arrival_gap_ms']):>8} {r(o['arrival_gap_ms'], 'p99'):>8}"
      f" {o['arrival_gaps_over_3_periods']:5} {r(b['arrival_gap_ms']):>7} {r(o['stamp_gap_ms']):>7}"
      f" {r(o['plain_sleeper_late_ms']):>7} {o['plain_sleeper_late_over_2_periods']:7}"
      f" {r(o['fifo_sleeper_late_ms']):>6}  ({d['answer']['evaluations']} evaluations,"
      f" {d['answer']['message'] or 'ok'})")
PY
    done
done
"$py" - "$work/runs.jsonl" <<'PY'
import json, statistics, sys
runs = [json.loads(l) for l in open(sys.argv[1])]
print("per policy over the runs: median of the longest gap, of the stamps' longest gap and of the")
print("plain sleeper's longest lateness (periods); gaps over 3 periods in all runs; median optimisation s")
for p in dict.fromkeys(r["policy"] for r in runs):
    ok = [r for r in runs if r["policy"] == p and "error" not in r]
    if not ok:
        continue
    o = [r["optimising"] for r in ok]
    med = lambda k: statistics.median(x[k]["max"] / 10 for x in o)
    print(f"{p:7} gap {med('arrival_gap_ms'):.2f}  stamps {med('stamp_gap_ms'):.2f}"
          f"  plain {med('plain_sleeper_late_ms'):.2f}"
          f"  >3T {sum(x['arrival_gaps_over_3_periods'] for x in o)}"
          f"  optimisation {statistics.median(x['seconds'] for x in o):.1f} s  ({len(ok)} runs)")
PY
echo "ratios to the 10 ms period T: gap = the longest arrival gap of /joint_trajectory at the"
echo "subscriber during the optimisation (p99 beside it, >3T: how many gaps exceed 3 periods),"
echo "before = the longest in the 2 s before the call, stamps = the longest gap between the stamps"
echo "received, plain / fifo = the longest wake-up lateness of a normal / SCHED_FIFO 100 Hz sleeper"
echo "during the optimisation (>2T: how many times the plain one was more than 2 periods late)"

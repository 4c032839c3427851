#!/usr/bin/env bash
# Open loop against closed loop on the simulated robot (sim/robot_sim.py, MuJoCo), lock-stepped
# with the node through /clock (use_sim_time), both over ROS 2: for each step length and servo
# stiffness the walk to the 12th touchdown, open loop (node.stabiliser.enabled false) and closed
# loop (the params' stabiliser), and for each push direction a series of pushes of growing
# impulse on the torso at the start of a left single support (walk-relative 3.6 s, then every
# 2.4 s: 5, 10, ... 40 N for 0.1 s) until the robot falls: the largest impulse survived. Each
# walk's gait comes from `re-gait call optimize --iterations 50 --seed SEED --apply` (SEED=1) and
# is kept in one gait cache for the whole run, so open and closed loop walk the same gait. Prints
# a Markdown table.
#
#   bash benches/closed_loop.sh                        # everything (about 30 min here)
#   STEPS_M="0.04" STIFFNESS="0.7" CONDITIONS="" PUSHES="" bash benches/closed_loop.sh
#   KEEP=DIR bash benches/closed_loop.sh               # keep the traces and summaries in DIR
#   MODES=closed NODE_ARGS="-p cost.max_effort_fraction:=0.8" PUSHES=forward bash benches/closed_loop.sh
#   NODE_ARGS="-p node.stabiliser.pitch.ankle_p:=0.8" bash benches/closed_loop.sh   # other gains
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bin="${RE_GAIT_BIN:-}"
if [[ -z "$bin" ]]; then
    cargo build --release --quiet
    bin="$root/target/release/re-gait"
fi
ros_python="${RE_GAIT_ROS_PYTHON:-$(bash tests/peers/setup_ros.sh | tail -n 1)}"
steps_m="${STEPS_M:-0.04 0.06}"
stiffness="${STIFFNESS:-0.7 1.0 1.4}"
pushes="${PUSHES-forward backward left}"
node_args="${NODE_ARGS:-}"
modes="${MODES:-open closed}"
seed="${SEED:-1}"
if [[ -n "${KEEP:-}" ]]; then
    work="$KEEP"
    mkdir -p "$work"
else
    work="$(mktemp -d)"
    trap 'rm -rf "$work"' EXIT
fi
export XDG_CACHE_HOME="$work/cache"

# walk TAG STEP_M MODE SIM_ARGS...: one lock-stepped walk; its summary in $work/TAG.json.
walk() {
    local tag="$1" step="$2" mode="$3"
    shift 3
    local extra=()
    case "$mode" in
    open) extra=(-p node.stabiliser.enabled:=false) ;;
    # The stabiliser without the ankle compliance (the torso's attitude only).
    attitude) extra=(-p node.stabiliser.cop.roll_gain_rad_s_per_m:=0 -p node.stabiliser.cop.pitch_gain_rad_s_per_m:=0) ;;
    esac
    export ROS_DOMAIN_ID=$((100 + RANDOM % 100))
    # shellcheck disable=SC2086
    env -u RMW_IMPLEMENTATION "$bin" --ros-args -p use_sim_time:=true "${extra[@]}" $node_args \
        >"$work/$tag.node.log" 2>&1 &
    local node=$!
    RMW_IMPLEMENTATION=rmw_fastrtps_cpp \
        FASTRTPS_DEFAULT_PROFILES_FILE="$root/tests/peers/fastdds_lo.xml" \
        FASTDDS_DEFAULT_PROFILES_FILE="$root/tests/peers/fastdds_lo.xml" \
        "$ros_python" sim/robot_sim.py --lockstep --quiet --duration 300 --json "$work/$tag.json" \
        --trace "$work/$tag.csv" \
        "$@" >/dev/null 2>"$work/$tag.sim.log" &
    local sim=$!
    env -u RMW_IMPLEMENTATION "$bin" call optimize --step-length "$step" --iterations 50 \
        --seed "$seed" --apply --timeout-s 200 >"$work/$tag.optimize.log" 2>&1 ||
        echo "$tag: re-gait call optimize failed (see $work/$tag.optimize.log)" >&2
    wait "$sim" || true
    kill -INT "$node" 2>/dev/null || true
    wait "$node" 2>/dev/null || true
}

label() {
    case "$1" in
    attitude) echo "closed loop, attitude only" ;;
    *) echo "$1 loop" ;;
    esac
}

row() {
    python3 - "$@" <<'PY'
import json, re, sys
label, path, answer = sys.argv[1], sys.argv[2], sys.argv[3]
s = json.load(open(path))
m = re.search(r"^cost: *([0-9.eE+-]+)", open(answer).read(), re.M)
cost = f"{float(m.group(1)):.4f}" if m else "?"
c = s.get("cop", {})
fell = f"at {s['fall_time_s']:.2f} s" if s.get("fell") else "no"
pct = lambda x: "" if x is None else f"{100 * x:.2f} %"
mm = lambda x: "" if x is None else f"{1000 * x:+.1f} mm"
push = s.get("largest_push_survived_Ns")
print(f"| {label} | {fell} | {s.get('steps')} | {pct(c.get('inside_planned_fraction'))} "
      f"| {mm(c.get('worst_planned_margin_m'))} | {s.get('worst_tilt_deg', 0):.1f} deg "
      f"| {'' if push is None and not s.get('pushes') else (push if push is not None else 'none')} "
      f"| {cost} |")
PY
}

echo "| run (lock-step with the node, 50-iteration gait) | fell | touchdowns | CoP inside the planned support | worst planned margin | worst tilt | largest push survived, N s | gait cost |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
for step in $steps_m; do
    for k in $stiffness; do
        for mode in $modes; do
            tag="s${step}_k${k}_$mode"
            walk "$tag" "$step" "$mode" --max-steps 12 --stiffness "$k"
            row "$step m, stiffness $k, $(label "$mode")" "$work/$tag.json" "$work/$tag.optimize.log"
        done
    done
done
# Other disturbances at 0.04 m (the tile heights, the IMU's noise and bias: sim/README.md).
conditions="${CONDITIONS-floor floor2 floor3 friction imu_bias imu_dropout}"
for c in $conditions; do
    case "$c" in
    floor) label="floor steps +-5 mm (seed 1)"; args=(--floor-steps 0.005) ;;
    floor2) label="floor steps +-5 mm (seed 2)"; args=(--floor-steps 0.005 --floor-seed 2) ;;
    floor3) label="floor steps +-5 mm (seed 3)"; args=(--floor-steps 0.005 --floor-seed 3) ;;
    friction) label="friction 0.5"; args=(--friction 0.5) ;;
    imu_bias) label="an uncalibrated MPU-6050's bias and noise"; args=(--imu-bias mpu6050) ;;
    imu_dropout) label="the IMU silent for 1 s mid-walk (from 12 s)"; args=(--imu-dropout-at 12 --imu-dropout-for 1) ;;
    *) echo "unknown condition $c" >&2; exit 2 ;;
    esac
    for mode in $modes; do
        tag="c_${c}_$mode"
        walk "$tag" 0.04 "$mode" --max-steps 12 "${args[@]}"
        row "0.04 m, $label, $(label "$mode")" "$work/$tag.json" "$work/$tag.optimize.log"
    done
done
for dir in $pushes; do
    args=()
    f=5
    t=3.6
    while [[ $f -le 40 ]]; do
        args+=(--push "$f,$dir,$t,0.1")
        f=$((f + 5))
        t=$(echo "$t + 2.4" | bc)
    done
    for mode in $modes; do
        tag="push_${dir}_$mode"
        walk "$tag" 0.04 "$mode" --max-steps 60 --push-from walk "${args[@]}"
        row "0.04 m, pushes $dir (0.5 to 4.0 N s), $(label "$mode")" "$work/$tag.json" "$work/$tag.optimize.log"
    done
done

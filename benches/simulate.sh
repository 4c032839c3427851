#!/usr/bin/env bash
# Walk the default gait in MuJoCo for several step lengths and print the figures:
#
#   bash benches/simulate.sh                 # step lengths 0.02 0.04 0.06 m
#   bash benches/simulate.sh 0.03 0.05       # others
#   RE_GAIT_OUT=out/sim bash benches/simulate.sh   # keep walk.csv, simulation.json, trace per length
#   RE_GAIT_SIM_ARGS="--velocity-ff" bash benches/simulate.sh   # extra mujoco_walk.py options
#
# Per length: `re-gait optimize --step-length L --quiet` (default iterations), then
# tests/peers/mujoco_walk.py on its walk.csv (the model and the pass rule are in its docstring).
set -euo pipefail
cd "$(dirname "$0")/.."

py="${RE_GAIT_PYTHON:-$(bash tests/peers/setup_venv.sh | tail -n 1)}"
cargo build --release --quiet
bin=target/release/re-gait
out="${RE_GAIT_OUT:-$(mktemp -d)}"
lengths=("$@")
[[ ${#lengths[@]} -gt 0 ]] || lengths=(0.02 0.04 0.06)

printf '%-7s %-5s %-9s %-8s %-8s %-9s %-10s %-9s %-6s %s\n' \
    step fell progress need speed tilt_deg cop_mm early_ms steps verdict
for l in "${lengths[@]}"; do
    d="$out/step_$l"
    mkdir -p "$d"
    "$bin" optimize --step-length "$l" --out "$d" --quiet >"$d/optimize.log"
    # shellcheck disable=SC2086
    "$py" tests/peers/mujoco_walk.py "$d/walk.csv" urdf/robo_erectus.urdf --step-length "$l" \
        --json "$d/simulation.json" --trace "$d/simulation_trace.csv" ${RE_GAIT_SIM_ARGS:-} >/dev/null
    "$py" - "$d/simulation.json" "$l" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); l = float(sys.argv[2])
print("%-7s %-5s %-9.3f %-8.3f %-8.3f %-9.1f %-10.1f %-9s %-6s %s" % (
    l, s["fell"], s["progress_m"], s["required_progress_m"], s["speed_m_per_s"], s["worst_tilt_deg"],
    1000 * (s["worst_cop_margin_m"] or 0), s["worst_early_touchdown_ms"], s["steps"],
    "pass" if s["pass"] else "FAIL: " + "; ".join(s["reasons"])))
PY
done
echo "files: $out"

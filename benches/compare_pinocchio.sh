#!/usr/bin/env bash
# Times re-gait's model and Pinocchio's rnea on the same URDF in one run, and prints both medians
# and the ratio ours / Pinocchio.
#
#   benches/compare_pinocchio.sh                 # the 23-DOF robo_erectus.urdf
#   RE_GAIT_PYTHON=/path/to/venv/python benches/compare_pinocchio.sh
#
# Ours: `cargo bench --bench model` (criterion; medians read from
# target/criterion/robo_erectus/<bench>/new/estimates.json). Pinocchio: benches/pin_rnea.py in the
# peers' venv (RE_GAIT_PYTHON, else the one tests/peers/setup_venv.sh makes). Pinocchio's figures
# are measured from Python, so they include the Python -> C++ call overhead; the script measures
# that overhead too, and a second ratio subtracts it (one call for rnea, three for fk + com + rnea).
# The machine may be shared: run it twice and trust figures that agree.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
urdf="urdf/robo_erectus.urdf"
target_dir="${CARGO_TARGET_DIR:-$root/target}"

py="${RE_GAIT_PYTHON:-}"
if [[ -z "$py" ]]; then
    py="$(tests/peers/setup_venv.sh | tail -n1)"
fi

echo "== re-gait: cargo bench --bench model" >&2
cargo bench --bench model -- robo_erectus >&2

echo "== Pinocchio: benches/pin_rnea.py $urdf" >&2
pin_json="$("$py" benches/pin_rnea.py "$urdf")"

"$py" - "$target_dir/criterion/robo_erectus" "$pin_json" <<'PYEOF'
import json
import sys
from pathlib import Path

crit, pin = Path(sys.argv[1]), json.loads(sys.argv[2])


def ours(bench):
    est = json.loads((crit / bench / "new" / "estimates.json").read_text())
    return est["median"]["point_estimate"]


overhead = pin["call_overhead_ns"]
rows = [
    # (what, our bench, Pinocchio's figure, Python calls in Pinocchio's figure)
    ("rnea alone", "rnea", "rnea_ns", 1),
    ("full evaluation vs fk+com+rnea", "full_evaluation", "rnea_fk_com_ns", 3),
]
print(f"\nrobo_erectus.urdf (nv = {pin['nv']}), median ns per evaluation, "
      f"Pinocchio {pin['pinocchio']} on Python {pin['python']}")
print(f"{'comparison':<32} {'re-gait':>9} {'Pinocchio':>10} {'ratio':>7} "
      f"{'Pin - calls':>12} {'ratio':>7}")
for what, bench, key, calls in rows:
    a, b = ours(bench), pin[key]
    cpp = b - calls * overhead
    cpp_ratio = f"{a / cpp:7.2f}" if cpp > 0 else "    n/a"
    print(f"{what:<32} {a:9.0f} {b:10.0f} {a / b:7.2f} {cpp:12.0f} {cpp_ratio}")
print(f"\nother re-gait benches: fk_com {ours('fk_com'):.0f} ns, "
      f"base_for_fixed_link {ours('base_for_fixed_link'):.0f} ns")
print(f"Pinocchio's figures include the Python call overhead it measured: "
      f"{overhead:.0f} ns per call (pin.neutral through the same loop; bare loop "
      f"{pin['loop_overhead_ns']:.0f} ns).")
print("'Pin - calls' subtracts that overhead once per Python call: a rough C++-only figure.")
print("ratio = re-gait / Pinocchio; below 1 means re-gait is faster.")
print("The full evaluation does more than fk+com+rnea: two RNEA passes (contact wrench, then "
      "torques with the foot wrenches), the contact split and the support polygon.")
PYEOF

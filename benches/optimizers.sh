#!/usr/bin/env bash
# The optimiser benchmark: builds the release binary, then runs benches/optimizers.py with the
# peers' venv python (CMA-ES from the pinned `cmaes` package). Arguments go to the script:
#
#   benches/optimizers.sh                                  # 10 seeds, budgets 4000 and 8000, both URDFs
#   benches/optimizers.sh --seeds 3 --budgets 4000         # a quick look
#   RE_GAIT_PYTHON=/path/to/venv/python benches/optimizers.sh --out /tmp/bench
#
# The binary is copied first, so a rebuild during the run (the machine may be shared) cannot
# change it half way. Results: target/bench-optimizers/{table.md,results.json,convergence.svg}.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
target_dir="${CARGO_TARGET_DIR:-$root/target}"

py="${RE_GAIT_PYTHON:-}"
if [[ -z "$py" ]]; then
    py="$(tests/peers/setup_venv.sh | tail -n1)"
fi

echo "== cargo build --release" >&2
cargo build --release >&2

bin_copy="$(mktemp -d)/re-gait"
trap 'rm -rf "$(dirname "$bin_copy")"' EXIT
cp "$target_dir/release/re-gait" "$bin_copy"

"$py" benches/optimizers.py --binary "$bin_copy" "$@"

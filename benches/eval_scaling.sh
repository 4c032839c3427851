#!/usr/bin/env bash
# Evaluations per second of the default optimisation against the thread count (1, 2 and every
# core the machine has) and the samples per step (25, 50, 100 (the default), 200): one run of
# `re-gait optimize --seed 1 --iterations 40` each (801 evaluations), the rate from the
# optimisation's own elapsed_s in gait.yaml (without the final checks and figures). Release build.
#
#   bash benches/eval_scaling.sh
#   ITERATIONS=100 bash benches/eval_scaling.sh
#   BEFORE_BIN=/tmp/re-gait-old REPEAT=3 bash benches/eval_scaling.sh   # side by side, alternating
#
# With BEFORE_BIN, each cell runs that binary and this tree's in turn, REPEAT times (default 1),
# and prints the median rate of each and their ratio.
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${RE_GAIT_BIN:-}"
if [[ -z "$bin" ]]; then
    cargo build --release --quiet
    bin="target/release/re-gait"
fi
repeat="${REPEAT:-1}"
iterations="${ITERATIONS:-40}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cores="$(nproc)"
threads="1 2"
[[ "$cores" -gt 2 ]] && threads="$threads $cores"
echo "re-gait $(git rev-parse --short HEAD), $(date -u '+%F %H:%M UTC'), $cores cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
rate_of() {
    rm -rf "$work/out"
    "$1" optimize --seed 1 --iterations "$iterations" --threads "$2" --samples-per-step "$3" \
        --quiet --out "$work/out" >"$work/log" 2>&1 || { cat "$work/log" >&2; exit 1; }
    local secs evals
    secs=$(sed -n 's/^ *elapsed_s: \([0-9.]*\)$/\1/p' "$work/out/gait.yaml" | head -n1)
    evals=$(sed -n 's/^ *evaluations: \([0-9]*\)$/\1/p' "$work/out/gait.yaml" | head -n1)
    awk -v e="$evals" -v s="$secs" 'BEGIN {printf "%.0f", e / s}'
}
median() { tr ' ' '\n' | sed '/^$/d' | sort -n | awk '{a[NR] = $1} END {print (NR % 2 ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2)}'; }
if [[ -z "${BEFORE_BIN:-}" ]]; then
    printf '%-8s %-17s %12s\n' threads samples_per_step "per second"
else
    printf '%-8s %-17s %12s %12s %8s\n' threads samples_per_step "per second" "before" "ratio"
fi
for spp in 25 50 100 200; do
    for t in $threads; do
        now=""; before=""
        for ((r = 0; r < repeat; r++)); do
            [[ -z "${BEFORE_BIN:-}" ]] || before+=" $(rate_of "$BEFORE_BIN" "$t" "$spp")"
            now+=" $(rate_of "$bin" "$t" "$spp")"
        done
        n=$(echo "$now" | median)
        if [[ -z "${BEFORE_BIN:-}" ]]; then
            printf '%-8s %-17s %12s\n' "$t" "$spp" "$n"
        else
            b=$(echo "$before" | median)
            printf '%-8s %-17s %12s %12s %8.2f\n' "$t" "$spp" "$n" "$b" "$(awk -v a="$n" -v b="$b" 'BEGIN {print a / b}')"
        fi
    done
done

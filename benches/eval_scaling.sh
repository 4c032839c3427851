#!/usr/bin/env bash
# Evaluations per second of the default optimisation against the thread count (1, 2 and every
# core the machine has) and the samples per step (25, 50, 100 (the default), 200): one run of
# `re-gait optimize --seed 1 --iterations 40` each (801 evaluations), the rate from the
# optimisation's own elapsed_s in gait.yaml (without the final checks and figures). Release build.
#
#   bash benches/eval_scaling.sh
#   ITERATIONS=100 bash benches/eval_scaling.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin="target/release/re-gait"
iterations="${ITERATIONS:-40}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cores="$(nproc)"
threads="1 2"
[[ "$cores" -gt 2 ]] && threads="$threads $cores"
echo "re-gait $(git rev-parse --short HEAD), $(date -u '+%F %H:%M UTC'), $cores cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
printf '%-8s %-17s %12s %10s %12s\n' threads samples_per_step evaluations seconds "per second"
for spp in 25 50 100 200; do
    for t in $threads; do
        rm -rf "$work/out"
        "$bin" optimize --seed 1 --iterations "$iterations" --threads "$t" --samples-per-step "$spp" \
            --quiet --out "$work/out" >"$work/log" 2>&1 || { cat "$work/log"; exit 1; }
        secs=$(sed -n 's/^ *elapsed_s: \([0-9.]*\)$/\1/p' "$work/out/gait.yaml" | head -n1)
        evals=$(sed -n 's/^ *evaluations: \([0-9]*\)$/\1/p' "$work/out/gait.yaml" | head -n1)
        rate=$(awk -v e="$evals" -v s="$secs" 'BEGIN {printf "%.0f", e / s}')
        printf '%-8s %-17s %12s %10.3f %12s\n' "$t" "$spp" "$evals" "$secs" "$rate"
    done
done

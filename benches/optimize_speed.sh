#!/usr/bin/env bash
# The optimiser's speed before and after: builds a base commit (default: the merge-base of HEAD
# with main, the code before issue 14) into its own worktree and target directory under /tmp, and
# the current tree, then runs both alternately on the same machine in one run:
# `re-gait optimize --seed S` (the default: eda, P 20, 200 iterations, 2 threads) and
# `re-gait optimize --preset paper --seed S`, for each seed. Prints each run, then per variant the
# median wall time of the whole command, the median CPU time, the median final cost and the
# base/current ratio of the wall times; last, the evaluations per second of the default run at
# 1 and 2 threads (seed 1, the optimisation's own elapsed_s from gait.yaml).
#
#   bash benches/optimize_speed.sh                      # seeds 1-10
#   bash benches/optimize_speed.sh --seeds 1-3          # quick
#   bash benches/optimize_speed.sh --base b95b3aa
#   NEW_BIN=target/release/re-gait bash benches/optimize_speed.sh   # no build of the current tree
#
# The base build is kept in /tmp/re-gait-speed-base-<commit> (worktree and target) so a second
# run does not rebuild it; its dependencies are seeded from this tree's target/release when it
# does not exist yet. Remove that directory with `git worktree remove` when done.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
seeds="1-10"
base=""
while [[ $# -gt 0 ]]; do
    case "$1" in
    --seeds) seeds="$2"; shift 2 ;;
    --base) base="$2"; shift 2 ;;
    *) echo "unknown argument $1 (use --seeds A-B, --base COMMIT)" >&2; exit 2 ;;
    esac
done
[[ "$seeds" =~ ^([0-9]+)-([0-9]+)$ ]] || { echo "--seeds must be A-B, got $seeds" >&2; exit 2; }
first="${BASH_REMATCH[1]}"
last="${BASH_REMATCH[2]}"
[[ -n "$base" ]] || base="$(git merge-base HEAD main)"
base="$(git rev-parse --short "$base")"
target_dir="${CARGO_TARGET_DIR:-$root/target}"

new_bin="${NEW_BIN:-}"
if [[ -z "$new_bin" ]]; then
    cargo build --release --quiet
    new_bin="$target_dir/release/re-gait"
fi
base_dir="/tmp/re-gait-speed-base-$base"
if [[ ! -x "$base_dir/target/release/re-gait" ]]; then
    [[ -d "$base_dir/tree" ]] || git worktree add --detach "$base_dir/tree" "$base" >/dev/null
    if [[ ! -d "$base_dir/target/release" && -d "$target_dir/release/deps" ]]; then
        mkdir -p "$base_dir/target/release"
        cp -r "$target_dir/release/deps" "$target_dir/release/build" "$target_dir/release/.fingerprint" \
            "$base_dir/target/release/"
    fi
    (cd "$base_dir/tree" && CARGO_TARGET_DIR="$base_dir/target" cargo build --release --quiet --bin re-gait)
fi
base_bin="$base_dir/target/release/re-gait"

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
echo "re-gait $(git rev-parse --short HEAD) (base $base), $(date -u '+%F %H:%M UTC'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
printf '%-8s %-7s %4s %8s %8s %10s\n' variant code seed "wall s" "cpu s" cost
# One run: prints "wall cpu cost".
one() {
    local bin="$1" out="$2"
    shift 2
    local t0 t1
    t0=$(date +%s.%N)
    /usr/bin/time -f '%U %S' -o "$work/time" "$bin" optimize "$@" --quiet --out "$out" >"$work/log" 2>&1
    t1=$(date +%s.%N)
    local cost
    cost=$(sed -n 's/^cost \([0-9.e+-]*\) .*/\1/p' "$work/log" | tail -n1)
    [[ -n "$cost" ]] || { echo "no cost in the output of $bin optimize $*: $(cat "$work/log")" >&2; exit 1; }
    awk -v a="$t0" -v b="$t1" -v c="$cost" '{printf "%.3f %.2f %s\n", b - a, $1 + $2, c}' "$work/time"
}
for seed in $(seq "$first" "$last"); do
    for variant in default paper; do
        args=(--seed "$seed")
        [[ "$variant" == paper ]] && args+=(--preset paper)
        # Alternate which code goes first, so a drift in the machine's load hits both alike.
        order=(base new)
        (( seed % 2 == 0 )) && order=(new base)
        for code in "${order[@]}"; do
            bin="$new_bin"
            [[ "$code" == base ]] && bin="$base_bin"
            read -r wall cpu cost < <(one "$bin" "$work/out-$code" "${args[@]}")
            printf '%-8s %-7s %4s %8s %8s %10s\n' "$variant" "$code" "$seed" "$wall" "$cpu" "$cost"
            echo "$variant $code $seed $wall $cpu $cost" >>"$work/runs"
        done
    done
done
echo
printf '%-8s %-5s %13s %12s %12s %11s\n' variant code "median wall s" "median cpu s" "median cost" "base/new"
for variant in default paper; do
    for code in base new; do
        awk -v v="$variant" -v c="$code" '$1 == v && $2 == c {print $4, $5, $6}' "$work/runs" >"$work/sel"
        med() { sort -g -k"$1" "$work/sel" | awk -v k="$1" '{a[NR] = $k} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
        echo "$variant $code $(med 1) $(med 2) $(med 3)" >>"$work/medians"
    done
done
while read -r variant code wall cpu cost; do
    ratio=""
    if [[ "$code" == new ]]; then
        bw=$(awk -v v="$variant" '$1 == v && $2 == "base" {print $3}' "$work/medians")
        ratio=$(awk -v a="$bw" -v b="$wall" 'BEGIN {printf "%.2f", a / b}')
    fi
    printf '%-8s %-5s %13.3f %12.2f %12.6f %11s\n' "$variant" "$code" "$wall" "$cpu" "$cost" "$ratio"
done <"$work/medians"
echo
echo "evaluations per second, default run, seed 1 (the optimisation's elapsed_s):"
printf '%-5s %8s %12s %12s\n' code threads evaluations "per second"
for code in base new; do
    bin="$new_bin"
    [[ "$code" == base ]] && bin="$base_bin"
    for threads in 1 2; do
        one "$bin" "$work/scale" --seed 1 --threads "$threads" >/dev/null
        evals=$(sed -n 's/^ *evaluations: \([0-9]*\)$/\1/p' "$work/scale/gait.yaml" | head -n1)
        secs=$(sed -n 's/^ *elapsed_s: \([0-9.]*\)$/\1/p' "$work/scale/gait.yaml" | head -n1)
        awk -v c="$code" -v t="$threads" -v e="$evals" -v s="$secs" \
            'BEGIN {printf "%-5s %8s %12s %12.0f\n", c, t, e, e / s}'
    done
done

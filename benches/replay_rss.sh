#!/usr/bin/env bash
# Memory of `re-gait replay --loop`: plays a 1000-message bag (std_msgs/String, 1 ms apart,
# written with rosbags from the peers' venv) over and over at --rate 1000 for SECONDS_TO_RUN
# (default 60, at least 11), reads the player's resident set (VmRSS, /proc/PID/status) after a
# 10 s warm-up and at the end, and prints both, the growth and the messages published in all.
# Constant memory shows as a growth near 0 however long it runs.
#
#   benches/replay_rss.sh                  # builds the release binary first
#   RE_GAIT_BIN=path/to/re-gait SECONDS_TO_RUN=180 benches/replay_rss.sh
set -euo pipefail
cd "$(dirname "$0")/.."

bin="${RE_GAIT_BIN:-}"
if [[ -z "$bin" ]]; then
    cargo build --release --quiet
    bin="target/release/re-gait"
fi
python="${RE_GAIT_PYTHON:-$(bash tests/peers/setup_venv.sh | tail -n 1)}"
total="${SECONDS_TO_RUN:-60}"
warmup=10
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$python" - "$work/bag" <<'PY'
import sys
from pathlib import Path
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore
ts = get_typestore(Stores.ROS2_JAZZY)
String = ts.types["std_msgs/msg/String"]
with Writer(Path(sys.argv[1]), version=9) as w:
    c = w.add_connection("/chatter", String.__msgtype__, typestore=ts)
    for i in range(1000):
        data = ts.serialize_cdr(String(data=f"m{i}"), String.__msgtype__)
        w.write(c, 1_000_000_000 + i * 1_000_000, data)
PY
rss() { awk '/^VmRSS:/ { print $2 }' "/proc/$1/status"; }
ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( RANDOM % 50 + 180 ))}" \
    "$bin" replay "$work/bag" --loop --rate 1000 --spin-ms 0 2>"$work/replay.log" &
pid=$!
sleep "$warmup"
r0="$(rss "$pid")"
sleep "$(( total - warmup ))"
r1="$(rss "$pid")"
kill -INT "$pid"; wait "$pid" || true
published="$(grep -o 'published /chatter [0-9]*' "$work/replay.log" | awk '{ print $3 }')"
echo "replay --loop for $total s: VmRSS $r0 KiB at $warmup s, $r1 KiB at $total s, growth $(( r1 - r0 )) KiB; $published messages published in all"

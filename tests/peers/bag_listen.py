#!/usr/bin/env python3
"""An independent Cyclone DDS subscriber for the bag tests: subscribes rt/joint_trajectory,
rt/zmp and rt/diagnostics (reliable, keep-last 10000) and, for every valid sample, records its
header.stamp, the time it was taken here (time.time_ns()) and its source timestamp (the
writer's publish time). Ends --idle s after the last sample (or after --timeout s with none).
Prints one JSON object: per topic, a list of [stamp_ns, taken_ns, source_ns] (for /diagnostics
followed by the first status's level and message).

Run with CYCLONEDDS_URI pointing at tests/peers/cyclone_lo.xml on loopback.
"""

import json
import sys
import time

from cyclonedds.domain import DomainParticipant
from cyclonedds.util import duration

from ddslib import DiagnosticArray, JointTrajectory, ZmpState, argument_parser, reader, reliable, wait_set
from peerlib import stamp_ns


def main():
    ap = argument_parser(__doc__)
    ap.add_argument("--idle", type=float, default=2.0)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--ready-file", help="written once the readers exist")
    args = ap.parse_args()
    dp = DomainParticipant(args.domain)
    qos = reliable(10000)
    readers = {
        "/joint_trajectory": reader(dp, "rt/joint_trajectory", JointTrajectory, qos),
        "/zmp": reader(dp, "rt/zmp", ZmpState, qos),
        "/diagnostics": reader(dp, "rt/diagnostics", DiagnosticArray, qos),
    }
    ws = wait_set(dp, readers.values())
    if args.ready_file:
        open(args.ready_file, "w").write("ready\n")
    got = {k: [] for k in readers}
    t0 = time.monotonic()
    last = None
    while True:
        now = time.monotonic()
        if last is None and now - t0 > args.timeout:
            break
        if last is not None and now - last > args.idle:
            break
        ws.wait(duration(milliseconds=5))
        for topic, r in readers.items():
            for s in r.take(N=1000):
                taken = time.time_ns()
                if not hasattr(s, "header"):
                    continue
                st = stamp_ns(s.header)
                src = getattr(getattr(s, "sample_info", None), "source_timestamp", 0) or 0
                row = [st, taken, int(src)]
                if topic == "/diagnostics" and s.status:
                    row += [int(s.status[0].level), s.status[0].message]
                got[topic].append(row)
                last = time.monotonic()
    print(json.dumps(got))
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""How evenly the node's stream arrives at a subscriber on the same machine while the node
optimises: an independent Cyclone DDS participant subscribes rt/joint_trajectory, records for
--before s, calls /optimize_gait the way rmw_cyclonedds does, and records until the answer.

    dds_gaps.py --domain D [--before 2] [--request '{"seed": 1}'] [--timeout 180]

Two sleeper processes run meanwhile, each waking at 100 Hz to absolute deadlines and noting how
late it woke: one at normal priority (as the subscriber), one at SCHED_FIFO 10 where allowed (only
the machine itself, not the threads on it, can make that one late). They are the machine's own
contribution to a gap.

Prints one JSON object: for the window before the call ("before") and the optimisation
("optimising", from the call to the answer): the arrival gaps of rt/joint_trajectory (ms: p50,
p99, max; how many exceed 3 periods) and the gaps of its stamps (the node's own timing), and each
sleeper's lateness in the same windows (how many exceed 2 periods); the answer. Run with CYCLONEDDS_URI pointing at tests/peers/cyclone_lo.xml.
"""

import json
import os
import signal
import subprocess
import sys
import tempfile
import time

PERIOD_S = 0.01


def sleeper(policy, out):
    """Wake every PERIOD_S to absolute deadlines until SIGTERM; write [[due, late s], ...]."""
    fifo_ok = None
    if policy == "fifo":
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
            fifo_ok = True
        except OSError as e:
            fifo_ok = f"SCHED_FIFO refused: {e}"
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    samples = []
    due = time.monotonic()
    while not stop:
        due += PERIOD_S
        left = due - time.monotonic()
        if left > 0:
            time.sleep(left)
        now = time.monotonic()
        samples.append((due, now - due))
        if now - due > PERIOD_S:
            due = now  # a long stall: measure the next period from here, not a burst of late ones
    with open(out, "w") as f:
        json.dump({"fifo": fifo_ok, "samples": samples}, f)
    return 0


def stats_ms(values):
    """p50, p99 and max of a list of seconds, in ms (None when empty)."""
    if not values:
        return None
    v = sorted(values)
    pick = lambda q: v[min(len(v) - 1, int(round(q * (len(v) - 1))))]
    return {"p50": pick(0.5) * 1e3, "p99": pick(0.99) * 1e3, "max": v[-1] * 1e3, "count": len(v)}


def gaps(times):
    return [b - a for a, b in zip(times, times[1:])]


def window_report(arrivals, lo, hi, sleepers):
    """Arrival and stamp gaps of the messages that arrived in [lo, hi] (with the one before, so
    the gap across lo counts), and each sleeper's lateness in it."""
    before = [a for a in arrivals if a[0] < lo][-1:]
    inside = before + [a for a in arrivals if lo <= a[0] <= hi]
    arrival = gaps([t for t, _ in inside])
    out = {
        "seconds": hi - lo,
        "messages": len(inside) - len(before),
        "arrival_gap_ms": stats_ms(arrival),
        "arrival_gaps_over_3_periods": sum(g > 3 * PERIOD_S for g in arrival),
        "stamp_gap_ms": stats_ms([g * 1e-9 for g in gaps(sorted(s for _, s in inside))]),
    }
    for name, (info, samples) in sleepers.items():
        late = [l for due, l in samples if lo <= due <= hi]
        out[f"{name}_sleeper_late_ms"] = stats_ms(late)
        out[f"{name}_sleeper_late_over_2_periods"] = sum(l > 2 * PERIOD_S for l in late)
        if info is not None and info is not True:
            out[f"{name}_sleeper_note"] = info
    return out


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "--sleeper":
        return sleeper(sys.argv[2], sys.argv[3])

    from cyclonedds.domain import DomainParticipant
    from cyclonedds.util import duration

    from ddslib import (JointTrajectory, argument_parser, gait_request, new_client_id, reader, reliable,
                        response_body, service_endpoints, wait_set)
    from peerlib import stamp_ns

    ap = argument_parser(__doc__)
    ap.add_argument("--before", type=float, default=2.0, help="recorded before the call, s")
    ap.add_argument("--request", default="{}", help="the /optimize_gait fields, JSON")
    ap.add_argument("--timeout", type=float, default=180.0, help="for discovery and the answer, s")
    args = ap.parse_args()
    fields = json.loads(args.request)

    tmp = tempfile.mkdtemp(prefix="dds_gaps_")
    children = {}
    for name in ("plain", "fifo"):
        path = os.path.join(tmp, f"{name}.json")
        children[name] = (subprocess.Popen([sys.executable, __file__, "--sleeper", name, path]), path)

    def finish(out, code, windows=None):
        sleepers = {}
        for name, (proc, path) in children.items():
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=10)
            with open(path) as f:
                d = json.load(f)
            sleepers[name] = (d["fifo"], d["samples"])
        if windows is not None:
            out.update(windows(sleepers))
        print(json.dumps(out))
        return code

    dp = DomainParticipant(args.domain)
    traj = reader(dp, "rt/joint_trajectory", JointTrajectory, reliable(4000))
    writer, replies = service_endpoints(dp, "optimize_gait", reliable(10))
    ws = wait_set(dp, [traj, replies])
    arrivals = []   # (arrival, stamp ns)
    answer = []
    client_id = new_client_id()
    request = gait_request(client_id, 1, fields)

    def pump(wait_ms=20):
        ws.wait(duration(milliseconds=wait_ms))
        now = time.monotonic()
        for m in traj.take(N=1000):
            if hasattr(m, "header"):  # not an invalid sample (a writer left)
                arrivals.append((now, stamp_ns(m.header)))
        for m in replies.take(N=10):
            if getattr(m, "client_id", None) == client_id and m.sequence == request.sequence:
                answer.append((now, response_body(m)))

    deadline = time.monotonic() + args.timeout
    while not (arrivals and writer.get_matched_subscriptions() and replies.get_matched_publications()):
        if time.monotonic() > deadline:
            return finish({"error": "no node matched (stream and /optimize_gait)"}, 2)
        pump(50)
    settle = time.monotonic() + 0.3  # the server matches our reply reader in the same round
    while time.monotonic() < settle:
        pump()
    before_start = time.monotonic()
    while time.monotonic() < before_start + args.before:
        pump()
    sent = time.monotonic()
    writer.write(request)
    while not answer and time.monotonic() < deadline:
        pump()
    if not answer:
        return finish({"error": "/optimize_gait did not answer"}, 3)
    answered, response = answer[0]
    del response["joint_names"], response["key_poses"]

    def windows(sleepers):
        return {
            "before": window_report(arrivals, before_start, sent, sleepers),
            "optimising": window_report(arrivals, sent, answered, sleepers),
        }

    return finish({"answer": response}, 0, windows)


if __name__ == "__main__":
    sys.exit(main())

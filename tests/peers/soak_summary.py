#!/usr/bin/env python3
"""The summary of the soak (benches/soak.sh): puts together what the main subscriber
(soak_listen.py), the driver (soak_drive.py) and the bag reader (bag_read.py, rosbags) reported,
with the node's exit status, its log and its memory, prints one block of figures and exits 1 if
a figure that must hold does not:

- no setpoint outside the URDF limits (and every message names the URDF's joints);
- the largest per-tick change at most 1 (as a fraction of the velocity limit);
- the bag's /joint_trajectory messages from the first stamp the subscriber received onwards are
  exactly those the subscriber received (compared stamp by stamp);
- the node exited 0 after SIGINT;
- every well-formed bad request answered with a refusal that names its field, and every
  malformed one dropped and logged by the node;
- the soak walked: the first /optimize_gait with apply succeeded and single support was seen.

Where the bag and the subscriber differ, the stamps missing on either side are shown in runs,
with what the stopped-and-killed subscriber was doing at the time.
"""

import argparse
import json
import os
import sys

import numpy as np


# The streams were best-effort (benches/soak.sh sets this above 273 Hz): a loss is allowed.
BEST_EFFORT = os.environ.get("SOAK_BEST_EFFORT") == "1"

def runs(stamps, period_ns):
    """Consecutive stamps (no more than 1.5 periods apart) as [first, last, count] runs."""
    out = []
    for s in stamps:
        if out and s - out[-1][1] <= 1.5 * period_ns:
            out[-1][1] = s
            out[-1][2] += 1
        else:
            out.append([int(s), int(s), 1])
    return out


PHASES = {"start": "running", "stop": "stopped", "cont": "running again", "kill": "killed"}


def victim_phases(stamps, victim):
    """What the victim subscriber was doing at each stamp (wall clock, ns): its last event."""
    times = np.array([e["wall_ns"] for e in victim], dtype=np.int64)
    names = ["none yet"] + [PHASES[e["event"]] for e in victim]
    return [names[i] for i in np.searchsorted(times, stamps, side="right")]


def compare(bag_stamps, rx, victim, period_ns, t_first):
    """The bag's trajectory stamps against those received."""
    bag = np.array(bag_stamps, dtype=np.int64)
    out = {"bag_total": int(bag.size), "received": int(rx.size)}
    if rx.size == 0:
        out["equal"] = False
        return out
    first = int(rx.min())
    from_first = bag[bag >= first]
    missing = np.setdiff1d(from_first, rx)
    extra = np.setdiff1d(rx, bag)
    out.update(before_first_received=int((bag < first).sum()), bag_from_first=int(from_first.size),
               missing_in_subscriber=int(missing.size), not_in_bag=int(extra.size),
               equal=bool(from_first.size == rx.size and missing.size == 0 and extra.size == 0),
               received_fraction=float(rx.size / from_first.size) if from_first.size else 0.0)
    for name, s in (("missing", missing), ("not_in_bag", extra)):
        if s.size:
            phases = victim_phases(s, victim)
            out[name + "_by_victim_phase"] = {p: phases.count(p) for p in sorted(set(phases))}
            out[name + "_runs"] = [{"from_s": (a - t_first) * 1e-9, "to_s": (b - t_first) * 1e-9,
                                    "count": n, "victim": victim_phases([a], victim)[0]}
                                   for a, b, n in runs(s, period_ns)[:10]]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for a in ("listen", "stamps", "drive", "bag", "node-log"):
        ap.add_argument(f"--{a}", required=True)
    ap.add_argument("--node-exit", type=int, required=True)
    ap.add_argument("--rss-start-kib", type=int, required=True)
    ap.add_argument("--rss-end-kib", type=int, required=True)
    ap.add_argument("--hwm-kib", type=int, required=True)
    ap.add_argument("--rss-log", help="lines 's KiB': the node's RSS every 10 s")
    ap.add_argument("--duration", type=float, required=True)
    ap.add_argument("--rate", type=float, required=True)
    ap.add_argument("--lookahead", required=True)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--json", help="write the figures here too")
    args = ap.parse_args()

    listen = json.load(open(args.listen))
    drive = json.load(open(args.drive))
    bag = json.load(open(args.bag))
    log = open(args.node_log, errors="replace").read().splitlines()
    rx = np.fromfile(args.stamps + ".trajectory", dtype=np.int64)
    rx_zmp = np.fromfile(args.stamps + ".zmp", dtype=np.int64)
    period_ns = 1e9 / args.rate
    tr = listen["trajectory"]
    t_first = int(rx.min()) if rx.size else 0

    topics = bag.get("topics", {})
    if "error" in bag:
        cmp_traj = {"equal": False, "error": bag["error"]}
        cmp_zmp = {}
    else:
        cmp_traj = compare(topics.get("/joint_trajectory", {}).get("stamps", []), rx,
                           drive["victim"], period_ns, t_first)
        cmp_zmp = compare(topics.get("/zmp", {}).get("stamps", []), rx_zmp, drive["victim"],
                          period_ns, t_first)
    diag = listen["diagnostics"]
    bag_stamps = np.array(topics.get("/joint_trajectory", {}).get("stamps", []), dtype=np.int64)
    bag_gap_ms = float(np.diff(bag_stamps).max()) * 1e-6 if bag_stamps.size > 1 else None
    rss_log = []
    if args.rss_log:
        for line in open(args.rss_log):
            t, _, kib = line.partition(" ")
            if kib.strip():
                rss_log.append([int(t), int(kib)])
    points = ",".join(map(str, tr["points_per_message"]))
    zmp = listen["zmp"]
    walk_share = 100.0 * zmp.get("walking", 0) / zmp["count"] if zmp["count"] else 0.0
    last = (diag.get("last") or {}).get("values", {})
    malformed_logged = sum("a malformed request dropped" in line for line in log)
    bad, mal, applies = drive["bad"], drive["malformed"], drive["applies"]
    first_apply = applies["each"][0] if applies["each"] else {}

    figures = {
        "binary": args.bin,
        "duration_s": args.duration,
        "servo_rate_hz": args.rate,
        "lookahead_points": args.lookahead,
        "ticks_received": tr["count"],
        "longest_stamp_gap_ms": tr["longest_gap_ms"],
        "longest_stamp_gap_in_bag_ms": bag_gap_ms,
        "stamp_gaps_over_2_periods": tr["gaps_over_2_periods"],
        "missed_ticks": last.get("missed_ticks"),
        "publish_failures": last.get("publish_failures"),
        "max_wake_late_ms": diag.get("max_wake_late_ms"),
        "max_tick_ms": diag.get("max_tick_ms"),
        "guard_trips": last.get("guard_trips"),
        "expired_commands": last.get("expired_commands"),
        "diagnostics_max_level": diag["max_level"],
        "setpoints_outside_limits": tr["outside_limits"],
        "name_mismatches": tr["name_mismatches"],
        "max_change_fraction": tr["max_change_fraction"],
        "max_change_at": tr["max_change_at"],
        "rss_start_kib": args.rss_start_kib,
        "rss_end_kib": args.rss_end_kib,
        "rss_peak_kib": args.hwm_kib,
        "rss_every_10_s": rss_log,
        "node_exit": args.node_exit,
        "walking_share_percent": walk_share,
        "applies": {k: applies[k] for k in ("sent", "answered", "succeeded", "refused")},
        "bad": {k: bad[k] for k in ("sent", "answered", "refused", "accepted", "unanswered")},
        "bad_not_naming_field": bad["not_naming_field"],
        "malformed_sent": mal["sent"],
        "malformed_logged": malformed_logged,
        "victim_events": {e: sum(v["event"] == e for v in drive["victim"])
                          for e in ("start", "stop", "cont", "kill")},
        "bag_trajectory": cmp_traj,
        "bag_zmp": cmp_zmp,
    }
    holds = [
        ("setpoints outside the URDF limits = 0",
         tr["outside_limits"] == 0 and tr["name_mismatches"] == 0 and tr["count"] > 0),
        ("largest per-tick change <= 1 of the velocity limit", tr["max_change_fraction"] <= 1.0),
        (("bag /joint_trajectory holds every received stamp, received >= 99 % of the bag (best-effort)"
          if BEST_EFFORT else "bag /joint_trajectory = received (from the first received stamp)"),
         (cmp_traj.get("not_in_bag") == 0 and cmp_traj.get("received_fraction", 0.0) >= 0.99)
         if BEST_EFFORT else cmp_traj.get("equal", False)),
        ("node exit 0 after SIGINT", args.node_exit == 0),
        ("every bad request refused, naming its field",
         bad["sent"] > 0 and bad["refused"] == bad["sent"] and not bad["not_naming_field"]),
        ("every malformed request dropped and logged", malformed_logged == mal["sent"]),
        ("walking: the first apply succeeded, single support seen",
         first_apply.get("success") is True and {"0", "1"} <= set(listen["zmp"]["phases"])),
    ]
    figures["must_hold"] = {name: ok for name, ok in holds}
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"figures": figures, "drive": drive, "listen": listen}, f, indent=1)

    ct = cmp_traj
    lines = [
        "== soak summary ==",
        f"binary               {args.bin}",
        f"run                  {args.duration:.0f} s at {args.rate:g} Hz, "
        f"look-ahead {args.lookahead} ({points} points per message), recording on",
        f"ticks received       {tr['count']} (/zmp {listen['zmp']['count']}, "
        f"/diagnostics {diag['count']})",
        f"longest stamp gap    {tr['longest_gap_ms']:.2f} ms received "
        f"({tr['gaps_over_2_periods']} gaps over 2 periods); in the bag (as published) "
        + (f"{bag_gap_ms:.2f} ms" if bag_gap_ms is not None else "none"),
        f"missed ticks         {figures['missed_ticks']} (node's /diagnostics, last status; "
        f"publish failures {figures['publish_failures']}, max wake late "
        f"{figures['max_wake_late_ms']} ms, max tick {figures['max_tick_ms']} ms over all "
        "statuses)",
        f"guard trips          {figures['guard_trips']}, expired commands "
        f"{figures['expired_commands']}, worst diagnostics level {diag['max_level']}",
        f"RSS                  {args.rss_start_kib} KiB at 10 s, {args.rss_end_kib} KiB at the "
        f"end (peak {args.hwm_kib} KiB)",
        "RSS by minute        " + (", ".join(f"{t} s {kib}" for t, kib in rss_log
                                            if t % 60 < 10 or t == rss_log[0][0]) or "none"),
        f"outside URDF limits  {tr['outside_limits']} values "
        f"({tr['outside_limit_messages']} messages; {tr['name_mismatches']} name mismatches)",
        f"per-tick change      {tr['max_change_fraction']:.4f} of v_lim x dt at most "
        f"({tr['pairs_by_gait_time']} of {tr['pairs']} pairs timed by gait_time) "
        f"at {json.dumps(tr['max_change_at'])}",
        f"walking              {walk_share:.1f} % of the /zmp received had gait_time > 0",
        f"gait applies         {applies['sent']} sent, {applies['answered']} answered: "
        f"{applies['succeeded']} succeeded, {applies['refused']} refused",
        f"bad requests         {bad['sent']} well-formed sent, {bad['answered']} answered, "
        f"{bad['refused']} refused, {bad['accepted']} accepted, "
        f"{len(bad['not_naming_field'])} not naming the field",
        f"malformed requests   {mal['sent']} sent ({mal['cut']} cut short, {mal['header_only']} "
        f"header only), {malformed_logged} dropped and logged by the node",
        f"victim subscriber    {figures['victim_events']}",
        f"bag /joint_trajectory {ct.get('bag_total')} in the bag, {ct.get('received')} received; "
        f"{ct.get('before_first_received')} before the first received stamp, "
        f"{ct.get('missing_in_subscriber')} missing in the subscriber, "
        f"{ct.get('not_in_bag')} received but not in the bag",
        f"bag /zmp             {cmp_zmp.get('bag_total')} in the bag, "
        f"{cmp_zmp.get('received')} received, {cmp_zmp.get('missing_in_subscriber')} missing",
        f"node exit            {args.node_exit}",
    ]
    for key in ("missing", "not_in_bag"):
        if key + "_by_victim_phase" in ct:
            lines.append(f"  {key.replace('_', ' ')} by what the victim was doing: "
                         f"{ct[key + '_by_victim_phase']}")
        for r in ct.get(key + "_runs", []):
            lines.append(f"  {key.replace('_', ' ')}: {r['count']} from {r['from_s']:.3f} s to "
                         f"{r['to_s']:.3f} s after the first stamp (victim {r['victim']})")
    if "error" in ct:
        lines.append(f"  bag: {ct['error']}")
    for a in applies["each"]:
        if not a.get("success"):
            lines.append(f"  apply seed {a['seed']}: {a}")
    for b in bad["not_naming_field"]:
        lines.append(f"  refusal not naming its field: {b}")
    for p in tr["problems"]:
        lines.append(f"  limit: {p}")
    lines.append("must hold:")
    for name, ok in holds:
        lines.append(f"  {'ok  ' if ok else 'FAIL'} {name}")
    print("\n".join(lines))
    return 0 if all(ok for _, ok in holds) else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Checks of sim/trajectory.py against joint_trajectory_controller's rules, with known answers
(numpy only). Run by tests/sim_walk.rs; prints one line per check and exits 1 on a failure.

    python sim/test_trajectory.py
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from trajectory import Follower  # noqa: E402

MS = 1_000_000
failures = []


def check(name, ok, detail=""):
    print(f"{'ok  ' if ok else 'FAIL'} {name}{': ' + detail if detail and not ok else ''}")
    if not ok:
        failures.append(name)


def close(a, b, tol=1e-9):
    return np.allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), atol=tol, rtol=0)


names = ["a", "b"]

# Cubic Hermite through the knots: positions and velocities at the knots are the points', and
# halfway between two knots the cubic's value is (q0 + q1) / 2 + h (v0 - v1) / 8.
f = Follower(names)
f.accept(1000 * MS, names, [(0.01, [1.0, 2.0], [10.0, 0.0]), (0.02, [1.1, 2.0], [0.0, 0.0])], 0)
q, qd = f.sample(1010 * MS, [0.0, 0.0])
check("hermite: at the first knot", close(q, [1.0, 2.0]) and close(qd, [10.0, 0.0]), f"{q} {qd}")
q, qd = f.sample(1015 * MS, [0.0, 0.0])
check("hermite: halfway", close(q, [1.05 + 0.01 * 10.0 / 8, 2.0]), f"{q}")
q, qd = f.sample(1020 * MS, [0.0, 0.0])
check("hermite: at the last knot", close(q, [1.1, 2.0]) and close(qd, [0.0, 0.0]), f"{q} {qd}")
q, qd = f.sample(1500 * MS, [0.0, 0.0])
check("after the end: the last point held, velocity 0", close(q, [1.1, 2.0]) and close(qd, [0.0, 0.0]))

# From the measured state (first message) at the start time to the first point.
f = Follower(names)
f.accept(0, names, [(0.01, [1.0, 1.0], [0.0, 0.0])], 2000 * MS)  # zero stamp: starts when received
check("nothing before the start time", f.sample(1999 * MS, [0.5, 0.5]) is None)
q, _ = f.sample(2000 * MS, [0.5, 0.5])
check("starts at the measured position", close(q, [0.5, 0.5]), f"{q}")
q, _ = f.sample(2005 * MS, [9.0, 9.0])
check("hermite from rest to rest: halfway is the mean", close(q, [0.75, 0.75]), f"{q}")

# Linear without velocities, in the message's joint order (b before a).
f = Follower(names)
f.accept(100 * MS, ["b", "a"], [(0.01, [2.0, 1.0], []), (0.03, [4.0, 3.0], [])], 0)
f.sample(100 * MS, [0.0, 0.0])
q, qd = f.sample(120 * MS, [0.0, 0.0])
check("linear, names mapped", close(q, [2.0, 3.0]) and close(qd, [100.0, 100.0]), f"{q} {qd}")

# A newer message replaces the old from its start time; before it, the old goes on, and the new
# one starts from the old one's setpoint at its start.
f = Follower(names)
f.accept(100 * MS, names, [(0.1, [1.0, 1.0], [])], 0)
f.accept(150 * MS, names, [(0.05, [0.0, 0.0], [])], 0)
q, _ = f.sample(125 * MS, [0.0, 0.0])
check("old goes on until the new start", close(q, [0.25, 0.25]), f"{q}")
q, _ = f.sample(150 * MS, [0.0, 0.0])
check("new starts from the old setpoint there", close(q, [0.5, 0.5]), f"{q}")
q, _ = f.sample(175 * MS, [0.0, 0.0])
check("then follows the new", close(q, [0.25, 0.25]), f"{q}")

# Refusals: an unknown joint, a missing one, a non-finite value; counted.
f = Follower(names)
e1 = f.accept(1, ["a", "c"], [(0.01, [0.0, 0.0], [])], 0)
e2 = f.accept(1, ["a"], [(0.01, [0.0], [])], 0)
e3 = f.accept(1, names, [(0.01, [0.0, float("nan")], [])], 0)
check("refusals named", "c" in (e1 or "") and "b" in (e2 or "") and "finite" in (e3 or ""), f"{e1} | {e2} | {e3}")
check("refusals counted, nothing followed", f.rejected == 3 and f.sample(10**12, [0.0, 0.0]) is None)

sys.exit(1 if failures else 0)

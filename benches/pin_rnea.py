#!/usr/bin/env python3
"""Reference timing of Pinocchio's RNEA on a URDF, to compare with re-gait's own model.

    python benches/pin_rnea.py URDF [--seconds S] [--states N] [--seed K]

Run it with the peers' venv (tests/peers/setup_venv.sh prints its python).

Builds the free-flyer model, draws N (1000) random states -- joint positions uniform within
the URDF limits, a random base position and orientation, normal random velocities and
accelerations -- and times, over a tight loop through those states:

  rnea_ns           pin.rnea(model, data, q, v, a)
  rnea_fk_com_ns    pin.forwardKinematics + pin.centerOfMass + pin.rnea (a "full
                    evaluation", comparable to our kinematics + dynamics + ZMP)
  call_overhead_ns  pin.neutral(model): a trivial call that crosses the same Python ->
                    Boost.Python -> C++ boundary and returns a vector
  loop_overhead_ns  the bare Python loop over the states, with no call at all

Every figure is the median over repetitions of (time of one pass over all states) / N,
measured with time.perf_counter_ns after a warm-up pass, with the garbage collector off
(*_min_ns: the fastest repetition, less disturbed by other load on a shared machine).
NOTE: these timings include the Python-to-C++ call overhead (argument conversion by
eigenpy, result allocation) and the loop itself, so they over-state what the C++ costs:
subtract call_overhead_ns (per call made) for a rough C++-only figure. pin.centerOfMass with
q runs its own forward pass, as Pinocchio's Python API does. The machine is shared: use the
median of several runs.

Prints one JSON line.
"""

import argparse
import gc
import json
import math
import platform
import statistics
import time

import numpy as np
import pinocchio as pin


def random_states(model, n, rng):
    """Lists of (q, v, a), each a contiguous float64 array, so the loop only indexes."""
    lower = model.lowerPositionLimit
    upper = model.upperPositionLimit
    qs, vs, accs = [], [], []
    for _ in range(n):
        q = pin.neutral(model)
        # Free-flyer (joint 1): position in a box around a standing height, uniform
        # random orientation (normalised Gaussian quaternion, Pinocchio order xyzw).
        q[0:3] = rng.uniform([-1.0, -1.0, 0.2], [1.0, 1.0, 1.0])
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        for jid in range(2, model.njoints):
            jm = model.joints[jid]
            iq = jm.idx_q
            if jm.nq == 1:
                lo, hi = lower[iq], upper[iq]
                if not (abs(lo) < 1e6 and abs(hi) < 1e6) or hi <= lo:  # no real limit
                    lo, hi = -math.pi, math.pi
                q[iq] = rng.uniform(lo, hi)
            elif jm.nq == 2 and jm.nv == 1:  # continuous joint: [cos, sin]
                th = rng.uniform(-math.pi, math.pi)
                q[iq], q[iq + 1] = math.cos(th), math.sin(th)
            else:
                q[iq:iq + jm.nq] = pin.randomConfiguration(model)[iq:iq + jm.nq]
        v = rng.normal(scale=1.0, size=model.nv)
        a = rng.normal(scale=5.0, size=model.nv)
        qs.append(np.ascontiguousarray(q))
        vs.append(np.ascontiguousarray(v))
        accs.append(np.ascontiguousarray(a))
    return qs, vs, accs


def median_ns_per_call(one_pass, n, seconds, min_reps=7):
    """Warm up, repeat one_pass() for about `seconds`: (median, min, reps), ns per state."""
    one_pass()
    per_call = []
    deadline = time.perf_counter_ns() + int(seconds * 1e9)
    gc_was_on = gc.isenabled()
    gc.disable()
    try:
        while len(per_call) < min_reps or time.perf_counter_ns() < deadline:
            t0 = time.perf_counter_ns()
            one_pass()
            per_call.append((time.perf_counter_ns() - t0) / n)
            if len(per_call) >= 10000:
                break
    finally:
        if gc_was_on:
            gc.enable()
    return statistics.median(per_call), min(per_call), len(per_call)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("urdf")
    parser.add_argument("--seconds", type=float, default=1.0,
                        help="time spent per measurement (default 1.0)")
    parser.add_argument("--states", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    model = pin.buildModelFromUrdf(args.urdf, pin.JointModelFreeFlyer())
    data = model.createData()
    qs, vs, accs = random_states(model, args.states, np.random.default_rng(args.seed))
    states = list(zip(qs, vs, accs))
    n = len(states)

    rnea = pin.rnea
    fk = pin.forwardKinematics
    com = pin.centerOfMass
    neutral = pin.neutral

    def pass_rnea():
        for q, v, a in states:
            rnea(model, data, q, v, a)

    def pass_full():
        for q, v, a in states:
            fk(model, data, q)
            com(model, data, q)
            rnea(model, data, q, v, a)

    def pass_overhead():
        for q, v, a in states:
            neutral(model)

    def pass_loop():
        for q, v, a in states:
            pass

    rnea_ns, rnea_min, reps = median_ns_per_call(pass_rnea, n, args.seconds)
    full_ns, full_min, _ = median_ns_per_call(pass_full, n, args.seconds)
    overhead_ns, _, _ = median_ns_per_call(pass_overhead, n, args.seconds / 2)
    loop_ns, _, _ = median_ns_per_call(pass_loop, n, args.seconds / 4)

    print(json.dumps({
        "urdf": args.urdf,
        "nq": model.nq,
        "nv": model.nv,
        "rnea_ns": round(rnea_ns, 1),
        "rnea_fk_com_ns": round(full_ns, 1),
        "rnea_min_ns": round(rnea_min, 1),
        "rnea_fk_com_min_ns": round(full_min, 1),
        "call_overhead_ns": round(overhead_ns, 1),
        "loop_overhead_ns": round(loop_ns, 1),
        "states": n,
        "reps": reps,
        "python": platform.python_version(),
        "pinocchio": pin.__version__,
    }))


if __name__ == "__main__":
    main()

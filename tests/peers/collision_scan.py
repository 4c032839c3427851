#!/usr/bin/env python3
"""Self-collision scan of a URDF's collision boxes over a re-gait walk, in MuJoCo.

    collision_scan.py URDF [WALK.csv] [--samples N] [--margin-rad R] [--seed S] [--json OUT]

Loads the URDF the way tests/peers/mujoco_walk.py does (`<compiler fusestatic="false">`, a free
joint on the root link, visuals discarded) and measures, for every pair of robot geoms
that MuJoCo itself would collide (its only default filter: not the same body, not a parent/child
pair of bodies, with welded bodies counted as one), the distance between the two boxes
(mj_geomDistance; < 0 is penetration depth). No extra exclusions.

Poses scanned, each reported separately:
  * zero   the URDF's zero pose (legs straight, arms hanging);
  * stand  the csv's first row (the crouched stand the walk starts from);
  * walk   every row of the csv (joint angles; base pose from the csv);
  * sweep  --samples random poses (default 20000, seed --seed): each joint uniform in the
           range the csv uses, widened by --margin-rad (default 0.1 rad) on both sides and
           clipped to the URDF limits (joints the csv holds still stay put). Tests the model's
           clearance beyond the one planned walk, so only pairs in one chain (one link an
           ancestor of the other: pelvis/thigh, shank/foot, ...), whose relative pose the joints
           between them set alone; pairs across limbs (left foot/right foot) depend on where the
           gait puts the legs and are checked on the walk's own rows.
Without a csv only the zero pose is scanned.

Per set: the smallest distance of any pair (the clearance), the pairs in contact (distance
<= 0, i.e. touching or overlapping) with their worst depth and how many poses, and the
closest pairs. MuJoCo's own count of contacts among those pairs (mj_collision, margin 0) is
reported too as a cross-check. Prints one JSON summary on stdout; exit status 1 if any pair touches.
"""

import argparse
import sys
from pathlib import Path

import mujoco
import numpy as np

from peerlib import print_summary, read_walk_csv

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "sim"))
from robot_model import mujoco_urdf  # noqa: E402

DISTMAX = 0.05  # m: pairs farther apart than this are reported as >= DISTMAX


def build_model(urdf_text):
    spec = mujoco.MjSpec.from_string(mujoco_urdf(urdf_text))
    root = spec.worldbody.first_body()  # the URDF's root link (pelvis; torso in re_sagittal7)
    if root is None:
        sys.exit("no links in the URDF")
    root.add_freejoint(name="base")
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1])
    return spec.compile()


def collidable_pairs(model):
    """Geom pairs MuJoCo's default filter lets through (floor left out)."""
    weld = model.body_weldid
    parent = model.body_parentid
    floor = model.geom("floor").id
    geoms = [g for g in range(model.ngeom) if g != floor and model.geom_bodyid[g] != 0]
    pairs = []
    for i, g1 in enumerate(geoms):
        for g2 in geoms[i + 1:]:
            if not (model.geom_contype[g1] & model.geom_conaffinity[g2]
                    or model.geom_contype[g2] & model.geom_conaffinity[g1]):
                continue
            w1 = weld[model.geom_bodyid[g1]]
            w2 = weld[model.geom_bodyid[g2]]
            if w1 == w2:
                continue
            p1, p2 = weld[parent[w1]], weld[parent[w2]]
            if w1 != 0 and w2 != 0 and (w1 == p2 or w2 == p1):
                continue
            pairs.append((g1, g2))
    return pairs


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("urdf")
    ap.add_argument("walk_csv", nargs="?")
    ap.add_argument("--samples", type=int, default=20000)
    ap.add_argument("--margin-rad", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", help="write the summary here too")
    args = ap.parse_args()

    model = build_model(open(args.urdf).read())
    data = mujoco.MjData(model)
    floor = model.geom("floor").id
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    jname = [model.joint(j).name for j in hinges]
    qadr = np.array([model.jnt_qposadr[j] for j in hinges])
    lo = np.array([model.jnt_range[j][0] for j in hinges])
    hi = np.array([model.jnt_range[j][1] for j in hinges])
    pairs = collidable_pairs(model)
    gname = [model.body(model.geom_bodyid[g]).name for g in range(model.ngeom)]
    fromto = np.zeros(6)

    def ancestors(b):
        out = set()
        while b != 0:
            b = model.body_parentid[b]
            out.add(b)
        return out

    def one_chain(p):
        b1, b2 = (int(model.geom_bodyid[g]) for g in p)
        return b1 in ancestors(b2) or b2 in ancestors(b1)

    chain_pairs = [p for p in pairs if one_chain(p)]

    def scan(poses, pairs=pairs):
        """poses: iterable of (base7 or None, q). Returns the set's summary."""
        pairset = set(pairs)
        best = {}  # pair -> min distance
        touching = {}  # pair -> number of poses with distance <= 0
        mj_contacts = 0
        n = 0
        for base, q in poses:
            data.qpos[:] = model.qpos0
            if base is not None:
                data.qpos[0:7] = base
            else:
                data.qpos[2] = 1.0  # well above the floor
            data.qpos[qadr] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
            mj_contacts += sum(1 for c in data.contact[: data.ncon]
                               if (min(c.geom1, c.geom2), max(c.geom1, c.geom2)) in pairset)
            for p in pairs:
                d = mujoco.mj_geomDistance(model, data, p[0], p[1], DISTMAX, fromto)
                if d < best.get(p, np.inf):
                    best[p] = d
                if d <= 0.0:
                    touching[p] = touching.get(p, 0) + 1
            n += 1
        name = lambda p: "%s/%s" % (gname[p[0]], gname[p[1]])
        closest = sorted(best.items(), key=lambda kv: kv[1])
        return {
            "poses": n,
            "min_distance_m": round(float(closest[0][1]), 5) if closest else None,
            "closest_pair": name(closest[0][0]) if closest else None,
            "touching_pairs": {name(p): {"poses": c, "worst_m": round(float(best[p]), 5)}
                               for p, c in sorted(touching.items(), key=lambda kv: best[kv[0]])},
            "mujoco_self_contacts": mj_contacts,
            "closest": {name(p): round(float(d), 5) for p, d in closest[:8]},
        }

    out = {"urdf": args.urdf, "collidable_pairs": len(pairs), "one_chain_pairs": len(chain_pairs)}
    out["zero"] = scan([(None, np.zeros(len(hinges)))])
    if args.walk_csv:
        header, rows = read_walk_csv(args.walk_csv)
        col = {c: i for i, c in enumerate(header)}
        missing = [j for j in jname if j not in col]
        if missing:
            sys.exit(f"{args.walk_csv}: no columns for {missing}")
        q = rows[:, [col[j] for j in jname]]
        base = rows[:, [col[c] for c in ("base_x", "base_y", "base_z",
                                          "base_qw", "base_qx", "base_qy", "base_qz")]]
        out["stand"] = scan([(base[0], q[0])])
        out["walk"] = scan(zip(base, q))
        qmin = np.maximum(q.min(axis=0) - args.margin_rad, lo)
        qmax = np.minimum(q.max(axis=0) + args.margin_rad, hi)
        # joints the walk leaves at a fixed angle stay there (the arms, waist, head)
        fixed = q.min(axis=0) == q.max(axis=0)
        qmin[fixed] = qmax[fixed] = q[0, fixed]
        rng = np.random.default_rng(args.seed)
        samples = qmin + rng.random((args.samples, len(hinges))) * (qmax - qmin)
        out["sweep"] = scan(((None, s) for s in samples), chain_pairs)
        out["sweep"]["ranges_rad"] = {j: [round(float(a), 3), round(float(b), 3)]
                                      for j, a, b, f in zip(jname, qmin, qmax, fixed) if not f}
    print_summary(out, args.json)
    sets = [out[k] for k in ("zero", "stand", "walk", "sweep") if k in out]
    return 1 if any(s["touching_pairs"] for s in sets) else 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Replay a re-gait walk (walk.csv from `re-gait optimize`) on the URDF in MuJoCo.

    mujoco_walk.py WALK.csv URDF [--json OUT] [--trace TRACE.csv] [--velocity-ff]

The robot floats free on a floor and is driven only by position servos limited to the URDF's
effort; nothing holds it up. Prints one JSON summary on stdout (and writes it to --json OUT);
exit status 0 whether or not it passes: the caller (tests/simulate.rs) judges the figures, and the
summary carries its own `pass` verdict and reasons.

The model is sim/robot_model.py's (the simulated robot, sim/robot_sim.py, runs the same one); it
is, and why each value (all derived from the URDF or from a hobby servo, none tuned to
make a walk pass):

* URDF loaded as a string with `<compiler fusestatic="false">` (else the massless sole links on
  fixed joints vanish) and `discardvisual` (visuals duplicate the collision boxes).
* A free joint on the root link `pelvis` (MuJoCo's URDF import welds the root otherwise).
* Floor: a plane at z = 0, sliding friction 1.0 (rubber-ish sole on a carpet/board, the
  "realistic ~1"), MuJoCo's default torsional 0.005 and rolling 1e-4. Contact softness
  solref = (0.01 s, 1): a critically damped contact with a 10 ms time constant, at least 2 time
  steps as MuJoCo requires for stability, stiff enough that the 4.6 kg robot sinks < 1 mm;
  solimp MuJoCo's default. Elliptic friction cones (the pyramid approximation leaks tangential
  force into the normal estimate, which would bias the centre of pressure).
* Time step 1 ms (the servo rate), integrator implicitfast (implicit in the actuator damping).
* Servos: one position actuator per revolute joint,
    tau = clamp(kp (q_ref - q) - kv qdot, -effort, +effort)
  - kp = effort / 3 deg = 2.94 / 0.05236 = 56.1 N m/rad: a digital hobby servo's proportional
    band, full stall torque at about 3 degrees of error (an analogue servo is softer).
  - kv = effort / no-load speed = 2.94 / 5.24 = 0.561 N m s/rad: the DC motor's back-EMF
    torque-speed line (the servo's torque falls to zero at its no-load speed), the only damping a
    hobby servo has.
  - forcerange +-effort (2.94 N m) from the URDF, on the total (nothing exceeds stall torque).
  - armature 0.01 kg m^2 per joint: the reflected rotor inertia of a 30 kg cm hobby servo
    (rotor ~1e-7 kg m^2 times a ~300:1 gear ratio squared = ~0.01); it also keeps the light arm
    links stable at 1 ms.
  - joint ranges from the URDF (limits active).
  - --velocity-ff adds the csv's joint velocity as a feed-forward: ctrl = q_ref + (kv/kp) qd_ref
    turns the damping term into kv (qd_ref - qdot). Off by default (hobby servos take positions).
* Self-collision: on between all links except parent/child pairs, MuJoCo's own rule and nothing
  more: the URDF's collision boxes are trimmed where they meet at the compound hip and ankle
  joints so that no other pair touches in the gait's joint ranges (urdf/make_urdf.py, checked by
  tests/peers/collision_scan.py). `--self-collision-hops N` (N > 1) also excludes pairs of links
  up to N joints apart, for a model whose boxes overlap there (listed in the summary). Contacts
  between the robot's own links are counted and reported, those in the first pose listed.

The run: the robot is placed at the csv's first row (base pose and joint angles), held by its
servos for a 0.5 s settle, then fed the csv's servo commands row by row at 1 kHz: the
`cmd_<joint>` columns, which are what re-gait's node streams (the planned angle plus the give its
servo model expects under the planned torque; the servo model is re-gait's, in
src/gait/servo.rs, with its own parameters, not read from here), or the joint angles for a csv
without them. Tracking errors are against the planned joint angles. It stops early
at a fall (torso tilt > 30 deg or pelvis below 70 % of its standing height).

Measured: torso tilt (pelvis z axis vs world z), pelvis height vs standing (its height after the
settle), forward progress of the pelvis (x after minus x before the replay), speed (progress
over the time from the first planned lift-off to the last planned touchdown), the centre of
pressure from the foot-floor contact forces (normal and friction forces of every contact on a
foot, their moment about the floor point taken at z = 0), its signed margin to the support polygon
the csv's phase column names (the stance foot's sole rectangle in single support, the hull of both
soles in double support; > 0 inside), the planned ZMP (csv) vs the simulated CoP, servo tracking
error and torque saturation, slip of the stance foot, steps made (touchdowns after >= 50 ms in the
air), and where the soles end up against the plan.
"""

import argparse
import math
import sys
from pathlib import Path

import mujoco
import numpy as np

from peerlib import print_summary, read_walk_csv

# The model is the simulated robot's (sim/robot_model.py), so that both run the same physics.
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "sim"))
from robot_model import (  # noqa: E402
    ARMATURE,
    DT,
    FRICTION,
    HEIGHT_FALL_RATIO,
    MIN_AIR_S,
    SETTLE_S,
    SOLES,
    SOLREF,
    TILT_FALL_DEG,
    build_model,
    contact_wrenches,
    floor_geoms,
    foot_geom,
    hull,
    lowest_corner,
    margin,
    sole_corners,
    tilt_deg,
)

COP_TOLERANCE_M = 0.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("walk_csv")
    ap.add_argument("urdf")
    ap.add_argument("--json", help="write the summary here too")
    ap.add_argument("--trace", help="write a per-ms trace (CSV) here")
    ap.add_argument("--velocity-ff", action="store_true", help="feed the csv's joint velocities forward")
    ap.add_argument("--step-length", type=float, help="commanded step length, m (for the pass rule)")
    ap.add_argument("--steps", type=int, default=10, help="commanded steps (for the pass rule; default 10)")
    ap.add_argument("--self-collision-hops", type=int, default=1,
                    help="exclude self-collision between links up to this many joints apart (default 1: "
                    "MuJoCo's parent/child rule only; 3 spans the hip and ankle compound joints)")
    diag = ap.add_argument_group("diagnostics only (NOT a hobby servo: never for the pass rule)")
    diag.add_argument("--kp-scale", type=float, default=1.0, help="multiply the servo kp and kv")
    diag.add_argument("--effort-scale", type=float, default=1.0, help="multiply the servo force range")
    args = ap.parse_args()

    header, rows = read_walk_csv(args.walk_csv)
    col = {n: i for i, n in enumerate(header)}
    for n in ("t", "phase", "base_x", "base_z", "base_qw", "zmp_x", "zmp_y"):
        if n not in col:
            sys.exit(f"{args.walk_csv}: no column {n}")
    j0, j1 = col["base_qz"] + 1, col["zmp_x"]
    joint_names = header[j0:j1]
    t_csv = rows[:, col["t"]]
    if len(rows) > 1 and not np.allclose(np.diff(t_csv), DT, atol=1e-6):
        sys.exit(f"{args.walk_csv}: samples are not at 1 kHz")
    q_ref = rows[:, j0:j1]
    # The servo commands re-gait streams (planned angle plus the servo model's give under load);
    # files without them (servo model off, or older) command the planned angles.
    cmd_cols = [col.get("cmd_" + j) for j in joint_names]
    cmd_ref = rows[:, cmd_cols] if None not in cmd_cols else q_ref
    qd_ref = np.gradient(q_ref, DT, axis=0)
    phase = rows[:, col["phase"]].astype(int)

    urdf_text = open(args.urdf).read()
    spec, model, servo = build_model(urdf_text, joint_names, args.kp_scale, args.effort_scale)
    data = mujoco.MjData(model)
    pelvis = model.body("pelvis").id
    qadr = np.array([model.jnt_qposadr[model.actuator_trnid[i, 0]] for i in range(model.nu)])
    dadr = np.array([model.jnt_dofadr[model.actuator_trnid[i, 0]] for i in range(model.nu)])
    feet = {s: foot_geom(model, s) for s in SOLES}
    foot_of_geom = {g: s for s, g in feet.items()}
    floor = model.geom("floor").id
    kp = np.array([servo[n]["kp"] for n in joint_names])
    kv = np.array([servo[n]["kv"] for n in joint_names])
    effort = np.array([servo[n]["effort"] for n in joint_names])

    # Initial state: the csv's first row.
    r0 = rows[0]
    data.qpos[0:3] = r0[col["base_x"] : col["base_x"] + 3]
    data.qpos[3:7] = r0[col["base_qw"] : col["base_qw"] + 4]
    data.qpos[qadr] = q_ref[0]
    mujoco.mj_forward(model, data)
    # Self-collision filter: MuJoCo skips parent/child pairs only. With `--self-collision-hops` > 1
    # pairs up to that many joints apart are excluded too (listed in the summary), for a model
    # whose boxes overlap across the compound hip or ankle joints. Any other self-contact during
    # the walk is counted.
    excluded = []
    if args.self_collision_hops > 1:
        parent = model.body_parentid
        def chain(b):
            out = [b]
            while b != 0:
                b = parent[b]
                out.append(b)
            return out
        chains = {b: chain(b) for b in range(1, model.nbody)}
        bodies_with_geoms = sorted(set(int(model.geom_bodyid[g]) for g in range(model.ngeom)) - {0})
        for i, a in enumerate(bodies_with_geoms):
            for b in bodies_with_geoms[i + 1 :]:
                ca, cb = chains[a], chains[b]
                common = next(x for x in ca if x in cb)
                hops = ca.index(common) + cb.index(common)
                if 1 < hops <= args.self_collision_hops:
                    excluded.append((model.body(a).name, model.body(b).name))
    if excluded:
        for b1, b2 in excluded:
            spec.add_exclude(bodyname1=b1, bodyname2=b2)
        model = spec.compile()
        data = mujoco.MjData(model)
    data.qpos[0:3] = r0[col["base_x"] : col["base_x"] + 3]
    data.qpos[3:7] = r0[col["base_qw"] : col["base_qw"] + 4]
    data.qpos[qadr] = q_ref[0]
    mujoco.mj_forward(model, data)
    initial_self = sorted(
        {
            tuple(sorted((model.body(model.geom_bodyid[c.geom1]).name, model.body(model.geom_bodyid[c.geom2]).name)))
            for c in (data.contact[i] for i in range(data.ncon))
            if floor not in (c.geom1, c.geom2)
        }
    )
    sole_z0 = {s: float(data.xpos[model.body(f"{s}_sole").id][2]) for s in SOLES}
    mass = float(model.body_subtreemass[0])
    weight = mass * 9.81

    def set_ctrl(k):
        c = cmd_ref[k].copy()
        if args.velocity_ff:
            c += kv / kp * qd_ref[k]
        data.ctrl[:] = c

    floors = floor_geoms(model)

    def foot_wrenches():
        """Per foot: total force and moment about the world origin, and contact count."""
        return contact_wrenches(model, data, floors, foot_of_geom)

    # Settle: hold the first row.
    settle_steps = int(round(SETTLE_S / DT))
    for _ in range(settle_steps):
        set_ctrl(0)
        mujoco.mj_step(model, data)
    stand_z = float(data.xpos[pelvis][2])
    start_x = float(data.xpos[pelvis][0])
    start_y = float(data.xpos[pelvis][1])
    tilt_after_settle = tilt_deg(data, pelvis)

    n = len(rows)
    worst_tilt, worst_tilt_t = tilt_after_settle, t_csv[0]
    min_height_ratio, min_height_t = 1.0, t_csv[0]
    worst_margin, worst_margin_t, worst_margin_phase = math.inf, None, None
    cop_zmp_err = []
    fell, fall_t, fall_reason = False, None, None
    max_err = np.zeros(model.nu)
    sat_ms = np.zeros(model.nu, dtype=int)
    other_contact_ms = 0
    self_contact_ms = 0
    self_pairs = {}
    airborne_ms = 0
    in_air = {s: 0 for s in SOLES}
    touchdowns = {s: 0 for s in SOLES}
    touch_x = {s: [] for s in SOLES}
    stance_anchor = {}
    max_slip, max_slip_t = 0.0, None
    # Per planned single support: the swing foot's load and how early it touched down.
    episodes = []
    trace = [] if args.trace else None
    # The plan's own pose, for the trace: the csv's base pose and joints through MuJoCo's kinematics.
    plan_data = mujoco.MjData(model) if args.trace else None
    contact_threshold = 0.02 * weight
    for k in range(n):
        set_ctrl(k)
        mujoco.mj_step(model, data)
        t = t_csv[k]
        tilt = tilt_deg(data, pelvis)
        z = float(data.xpos[pelvis][2])
        if tilt > worst_tilt:
            worst_tilt, worst_tilt_t = tilt, t
        if z / stand_z < min_height_ratio:
            min_height_ratio, min_height_t = z / stand_z, t
        q = data.qpos[qadr]
        err = np.abs(q - q_ref[k])
        max_err = np.maximum(max_err, err)
        force = data.actuator_force.copy()
        sat = np.abs(force) >= effort * 0.999
        sat_ms += sat
        w, pairs = foot_wrenches()
        if pairs:
            self_contact_ms += 1
            for pr in pairs:
                self_pairs[pr] = self_pairs.get(pr, 0) + 1
        others = [s for s in w if s not in SOLES]
        if others:
            other_contact_ms += 1
        F = sum((v[0] for v in w.values()), np.zeros(3))
        M = sum((v[1] for v in w.values()), np.zeros(3))
        cop = None
        m_k = None
        if F[2] > contact_threshold:
            cop = np.array([-M[1] / F[2], M[0] / F[2]])  # on the plane z = 0
            ph = phase[k]
            if ph in (0, 1):
                poly = hull(sole_corners(data, model, feet[SOLES[ph]]))
            else:
                poly = hull(np.vstack([sole_corners(data, model, feet[s]) for s in SOLES]))
            m_k = margin(poly, cop)
            if m_k < worst_margin:
                worst_margin, worst_margin_t, worst_margin_phase = m_k, t, int(ph)
            zmp = rows[k, [col["zmp_x"], col["zmp_y"]]]
            cop_zmp_err.append(float(np.linalg.norm(cop - zmp)))
        else:
            airborne_ms += 1
        # Steps: a foot loaded less than 2 % of the weight is in the air.
        for s in SOLES:
            loaded = w[s][0][2] > contact_threshold
            if not loaded:
                in_air[s] += 1
            else:
                if in_air[s] * DT >= MIN_AIR_S:
                    touchdowns[s] += 1
                    touch_x[s].append(float(data.xpos[model.body(f"{s}_sole").id][0]))
                in_air[s] = 0
        ph_k = phase[k]
        if ph_k in (0, 1):
            if not episodes or episodes[-1]["end_k"] != k - 1 or episodes[-1]["phase"] != ph_k:
                end = k
                while end + 1 < n and phase[end + 1] == ph_k:
                    end += 1
                episodes.append({"phase": int(ph_k), "t0": float(t), "t1": float(t_csv[end]), "end_k": k,
                                 "max_swing_load_N": 0.0, "first_swing_load_t": None, "air_ms": 0, "worst_margin_m": math.inf})
            e = episodes[-1]
            e["end_k"] = k
            sw = float(w[SOLES[1 - ph_k]][0][2])
            e["max_swing_load_N"] = max(e["max_swing_load_N"], sw)
            # A touchdown: the swing foot loaded after it has been in the air.
            if sw <= contact_threshold:
                e["air_ms"] += 1
            elif e["first_swing_load_t"] is None and e["air_ms"] * DT >= MIN_AIR_S:
                e["first_swing_load_t"] = float(t)
            if m_k is not None:
                e["worst_margin_m"] = min(e["worst_margin_m"], m_k)
        # Slip: horizontal drift of the planned stance foot while it carries load.
        ph = phase[k]
        for i, s in enumerate(SOLES):
            stance = ph == i or ph == 2
            loaded = w[s][0][2] > contact_threshold
            pos = data.xpos[model.body(f"{s}_sole").id][:2].copy()
            if stance and loaded:
                if s not in stance_anchor:
                    stance_anchor[s] = pos
                slip = float(np.linalg.norm(pos - stance_anchor[s]))
                if slip > max_slip:
                    max_slip, max_slip_t = slip, t
            else:
                stance_anchor.pop(s, None)
        if trace is not None:
            r = rows[k]
            plan_data.qpos[0:3] = r[col["base_x"] : col["base_x"] + 3]
            plan_data.qpos[3:7] = r[col["base_qw"] : col["base_qw"] + 4]
            plan_data.qpos[qadr] = q_ref[k]
            mujoco.mj_kinematics(model, plan_data)
            soles_z = [lowest_corner(d, model, feet[s]) for d in (data, plan_data) for s in SOLES]
            trace.append(
                [t, ph, *data.xpos[pelvis], tilt]
                + list(rows[k, [col["zmp_x"], col["zmp_y"]]])
                + (list(cop) if cop is not None else [math.nan, math.nan])
                + [m_k if m_k is not None else math.nan]
                + [w["left"][0][2], w["right"][0][2]]
                + [float(err.max()), joint_names[int(err.argmax())], int(sat.sum())]
                + list(q - q_ref[k])
                + list(force)
                + soles_z
            )
        if tilt > TILT_FALL_DEG or z < HEIGHT_FALL_RATIO * stand_z:
            fell, fall_t = True, t
            fall_reason = f"tilt {tilt:.1f} deg" if tilt > TILT_FALL_DEG else f"height {z / stand_z:.2f} of standing"
            break

    end_x = float(data.xpos[pelvis][0])
    end_y = float(data.xpos[pelvis][1])
    walking = np.nonzero(phase != 2)[0]
    if len(walking):
        walk_s = (walking[-1] - walking[0] + 1) * DT
    else:
        walk_s = 0.0
    # Count single-support phases (a left/right alternation is one step each).
    singles = 0
    prev = None
    for ph in phase:
        if ph in (0, 1) and ph != prev:
            singles += 1
        prev = ph if ph in (0, 1) else prev
    planned_base_dx = float(rows[-1, col["base_x"]] - rows[0, col["base_x"]])
    progress = end_x - start_x
    sole_final = {s: data.xpos[model.body(f"{s}_sole").id].tolist() for s in SOLES}
    order = np.argsort(-max_err)
    summary = {
        "csv": args.walk_csv,
        "urdf": args.urdf,
        "model": {
            "mass_kg": mass,
            "timestep_s": DT,
            "integrator": "implicitfast",
            "cone": "elliptic",
            "friction": FRICTION,
            "solref": list(SOLREF),
            "armature_kg_m2": ARMATURE,
            "servo_kp_Nm_per_rad": float(kp[0]),
            "servo_kv_Nms_per_rad": float(kv[0]),
            "servo_effort_Nm": float(effort[0]),
            "velocity_feedforward": bool(args.velocity_ff),
            "diagnostic_kp_scale": args.kp_scale,
            "diagnostic_effort_scale": args.effort_scale,
            "servo_commands": "cmd_<joint> columns" if cmd_ref is not q_ref else "joint angles",
            "self_collision_hops": args.self_collision_hops,
            "excluded_self_collisions": ["/".join(p) for p in excluded],
            "self_contacts_in_first_pose": ["/".join(p) for p in initial_self],
            "initial_sole_z_m": sole_z0,
        },
        "fell": fell,
        "fall_time_s": fall_t,
        "fall_reason": fall_reason,
        "simulated_s": (k + 1) * DT,
        "csv_s": n * DT,
        "standing_height_m": stand_z,
        "min_height_ratio": min_height_ratio,
        "min_height_time_s": min_height_t,
        "worst_tilt_deg": worst_tilt,
        "worst_tilt_time_s": worst_tilt_t,
        "tilt_after_settle_deg": tilt_after_settle,
        "progress_m": progress,
        "lateral_drift_m": end_y - start_y,
        "planned_progress_m": planned_base_dx,
        "walking_time_s": walk_s,
        "speed_m_per_s": progress / walk_s if walk_s > 0 else 0.0,
        "planned_single_supports": singles,
        "steps": int(sum(touchdowns.values())),
        "touchdowns": touchdowns,
        "touchdown_sole_x_m": touch_x,
        "final_sole_pos_m": sole_final,
        "worst_cop_margin_m": worst_margin if worst_margin != math.inf else None,
        "worst_cop_margin_time_s": worst_margin_t,
        "worst_cop_margin_phase": worst_margin_phase,
        "cop_tolerance_m": COP_TOLERANCE_M,
        "cop_vs_planned_zmp_m": {
            "mean": float(np.mean(cop_zmp_err)) if cop_zmp_err else None,
            "max": float(np.max(cop_zmp_err)) if cop_zmp_err else None,
        },
        "unloaded_ms": airborne_ms,
        "non_foot_floor_contact_ms": other_contact_ms,
        "self_contact_ms": self_contact_ms,
        "self_contact_pairs_ms": {"/".join(p): c for p, c in sorted(self_pairs.items(), key=lambda x: -x[1])},
        "max_stance_slip_m": max_slip,
        "max_stance_slip_time_s": max_slip_t,
        "max_tracking_error_rad": {joint_names[i]: float(max_err[i]) for i in order[:6]},
        "saturated_ms": {joint_names[i]: int(sat_ms[i]) for i in np.argsort(-sat_ms)[:6] if sat_ms[i]},
    }
    for e in episodes:
        e.pop("end_k")
        e["early_touchdown_ms"] = (
            round((e["t1"] + DT - e["first_swing_load_t"]) * 1000) if e["first_swing_load_t"] is not None else 0
        )
    summary["single_supports"] = episodes
    summary["worst_early_touchdown_ms"] = max((e["early_touchdown_ms"] for e in episodes), default=0)
    summary["max_swing_foot_load_N"] = max((e["max_swing_load_N"] for e in episodes), default=0.0)
    reasons = []
    if fell:
        reasons.append(f"fell at t = {fall_t:.3f} s ({fall_reason})")
    if summary["worst_cop_margin_m"] is not None and worst_margin < -COP_TOLERANCE_M:
        reasons.append(
            f"CoP {-worst_margin * 1000:.1f} mm outside the support polygon at t = {worst_margin_t:.3f} s"
        )
    if args.step_length is not None:
        need = 0.7 * args.step_length * args.steps
        summary["required_progress_m"] = need
        if progress < need:
            reasons.append(f"progress {progress:.3f} m < 0.7 x {args.step_length} m x {args.steps} steps = {need:.3f} m")
    if args.kp_scale != 1.0 or args.effort_scale != 1.0:
        reasons.append("diagnostic servo model (kp/effort scaled): not a pass")
    summary["pass"] = not reasons
    summary["reasons"] = reasons
    if trace is not None:
        names = (
            ["t", "phase", "pelvis_x", "pelvis_y", "pelvis_z", "tilt_deg", "zmp_x", "zmp_y", "cop_x", "cop_y",
             "cop_margin", "fz_left", "fz_right", "max_err", "max_err_joint", "n_saturated"]
            + [f"err_{j}" for j in joint_names]
            + [f"tau_{j}" for j in joint_names]
            + ["sole_z_left", "sole_z_right", "plan_sole_z_left", "plan_sole_z_right"]
        )
        with open(args.trace, "w") as f:
            f.write(",".join(names) + "\n")
            for r in trace:
                f.write(",".join(x if isinstance(x, str) else f"{x:.6g}" for x in r) + "\n")
    print_summary(summary, args.json)


if __name__ == "__main__":
    main()

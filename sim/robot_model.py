"""The MuJoCo model of a re-gait robot, shared by the simulated robot (sim/robot_sim.py) and the
offline replay check (tests/peers/mujoco_walk.py), so both run the same physics.

Needs numpy and mujoco only. The modelling choices, and why each value (all derived from the URDF
or from a hobby servo, none tuned to make a walk pass):

* URDF loaded as a string with `<compiler fusestatic="false">` (else the massless sole links on
  fixed joints vanish) and `discardvisual` (visuals duplicate the collision boxes).
* A free joint `base` on the root link `pelvis` (MuJoCo's URDF import welds the root otherwise).
* Floor: a plane at z = 0, sliding friction 1.0 (rubber-ish sole on a carpet/board), MuJoCo's
  default torsional 0.005 and rolling 1e-4. The floor's geoms have priority 1, so a contact takes
  the floor's friction (MuJoCo otherwise takes the larger of the two geoms', and the robot's are
  1: a floor of friction 0.5 would still grip at 1). Contact softness solref = (0.01 s, 1): critically
  damped with a 10 ms time constant (at least 2 time steps, as MuJoCo needs for stability), stiff
  enough that the 4.6 kg robot sinks < 1 mm; solimp MuJoCo's default. Elliptic friction cones (the
  pyramid approximation leaks tangential force into the normal estimate, which would bias the
  centre of pressure).
* Time step 1 ms, integrator implicitfast (implicit in the actuator damping).
* Servos: one position actuator per revolute joint, tau = clamp(kp (q_ref - q) - kv qdot, +-effort)
  - kp = effort / 3 deg (2.94 N m / 0.05236 rad = 56.1 N m/rad): a digital hobby servo's
    proportional band, full stall torque at about 3 degrees of error;
  - kv = effort / no-load speed (2.94 / 5.24 = 0.561 N m s/rad): the DC motor's back-EMF line;
  - force range +-effort from the URDF; armature 0.01 kg m^2 per joint (the reflected rotor
    inertia of a 30 kg cm hobby servo, ~1e-7 kg m^2 times a ~300:1 gear ratio squared);
  - joint ranges from the URDF (limits active).
* Self-collision: MuJoCo's own rule (all links except parent/child pairs).

Options the simulated robot adds (defaults leave the model above unchanged):
`kp_scale` (servo stiffness and damping together), `friction` (the floor's sliding friction) and
`floor_steps` (a floor of square tiles with seeded random heights instead of the plane).
"""

import math
import re
import sys

import mujoco
import numpy as np

DT = 1e-3
SETTLE_S = 0.5
FRICTION = 1.0
SOLREF = (0.01, 1.0)
SERVO_ERROR_AT_STALL_RAD = math.radians(3.0)
ARMATURE = 0.01
TILT_FALL_DEG = 30.0
HEIGHT_FALL_RATIO = 0.7
MIN_AIR_S = 0.05
SOLES = ("left", "right")  # phase 0 = left stance, 1 = right stance, 2 = double


def mujoco_urdf(urdf_text):
    """The URDF text as MuJoCo should compile it: `fusestatic="false"` (else the massless sole
    links on fixed joints vanish) and `discardvisual` (visuals duplicate the collision boxes)."""
    return re.sub(
        r"(<robot\b[^>]*>)",
        r'\1<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>',
        urdf_text,
        count=1,
    )


def urdf_velocity(urdf_text, joint):
    """A joint's velocity limit from the URDF text (rad/s)."""
    m = re.search(
        r'<joint\s+name="%s".*?<limit[^>]*velocity="([^"]+)"' % re.escape(joint), urdf_text, re.S
    )
    if not m:
        sys.exit(f"joint {joint}: no velocity limit in the URDF")
    return float(m.group(1))


class FloorSteps:
    """A floor of square tiles whose top faces sit at seeded random heights, uniform in
    [-height, +height]; the tile under the start (centred on the origin) is at 0."""

    def __init__(self, height_m, tile_m=0.1, seed=1, x_range=(-1.0, 3.0), y_range=(-1.0, 1.0)):
        if not (height_m > 0 and height_m <= 0.05):
            sys.exit(f"floor step height = {height_m} m is out of bounds: must be in (0, 0.05] m")
        if not (tile_m >= 0.02 and tile_m <= 1.0):
            sys.exit(f"floor tile size = {tile_m} m is out of bounds: must be in [0.02, 1] m")
        self.height, self.tile, self.seed = height_m, tile_m, seed
        rng = np.random.default_rng(seed)
        self.ix = range(int(math.floor(x_range[0] / tile_m)), int(math.ceil(x_range[1] / tile_m)) + 1)
        self.iy = range(int(math.floor(y_range[0] / tile_m)), int(math.ceil(y_range[1] / tile_m)) + 1)
        self.top = {}
        for i in self.ix:
            for j in self.iy:
                self.top[(i, j)] = 0.0 if (i, j) == (0, 0) else float(rng.uniform(-height_m, height_m))

    def height_at(self, x, y):
        key = (int(round(x / self.tile)), int(round(y / self.tile)))
        return self.top.get(key, -self.height)


def build_model(urdf_text, joint_names=None, kp_scale=1.0, effort_scale=1.0, friction=FRICTION,
                floor_steps=None, customize=None):
    """The MJCF: URDF + free base + floor + light + servos, compiled. Returns (spec, model,
    servo), servo[name] = {kp, kv, effort, no_load_speed}. `joint_names` (when given) must be the
    URDF's actuated joints in order. `customize(spec)` runs just before compiling (sensors, sites)."""
    if not (friction > 0 and friction <= 10):
        sys.exit(f"floor friction = {friction} is out of bounds: must be in (0, 10]")
    if not (kp_scale > 0 and kp_scale <= 10):
        sys.exit(f"servo stiffness scale = {kp_scale} is out of bounds: must be in (0, 10]")
    spec = mujoco.MjSpec.from_string(mujoco_urdf(urdf_text))
    spec.option.timestep = DT
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    pelvis = spec.body("pelvis")
    if pelvis is None:
        sys.exit("no link `pelvis` in the URDF")
    pelvis.add_freejoint(name="base")
    for g in spec.geoms:
        g.solref = SOLREF
    if floor_steps is None:
        floor = spec.worldbody.add_geom(
            name="floor",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[5, 5, 0.1],
            friction=[friction, 0.005, 1e-4],
        )
        floor.solref = SOLREF
        floor.priority = 1
    else:
        # A plane below the lowest tile (nothing should reach it), then the tiles: boxes 20 mm
        # deep whose top faces are the step heights.
        base = spec.worldbody.add_geom(
            name="floor",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[5, 5, 0.1],
            pos=[0, 0, -floor_steps.height - 0.02],
            friction=[friction, 0.005, 1e-4],
        )
        base.solref = SOLREF
        base.priority = 1
        h = floor_steps.tile / 2
        for (i, j), top in floor_steps.top.items():
            g = spec.worldbody.add_geom(
                name=f"floor_{i}_{j}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[h, h, 0.01],
                pos=[i * floor_steps.tile, j * floor_steps.tile, top - 0.01],
                friction=[friction, 0.005, 1e-4],
            )
            g.solref = SOLREF
            g.priority = 1
    spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1])
    servo = {}
    for j in spec.joints:
        if j.type != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        # The URDF effort arrives as the joint's actuator force range.
        effort = float(j.actfrcrange[1]) if j.actfrclimited else None
        if not effort:
            sys.exit(f"joint {j.name}: no effort limit in the URDF")
        kp = effort / SERVO_ERROR_AT_STALL_RAD * kp_scale
        vel = urdf_velocity(urdf_text, j.name)
        kv = effort / vel * kp_scale
        effort *= effort_scale
        j.armature = ARMATURE
        a = spec.add_actuator(name=j.name, target=j.name)
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=kp, kv=kv)
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-effort, effort]
        servo[j.name] = {"kp": kp, "kv": kv, "effort": effort, "no_load_speed": vel}
    if customize is not None:
        customize(spec)
    model = spec.compile()
    names = [model.actuator(i).name for i in range(model.nu)]
    if joint_names is not None and names != list(joint_names):
        sys.exit(f"csv joints {list(joint_names)} differ from the URDF's {names}")
    return spec, model, servo


def floor_geoms(model):
    """The ids of the floor's geoms (the plane, and the tiles of a stepped floor)."""
    return {g for g in range(model.ngeom) if (model.geom(g).name or "").startswith("floor")}


def foot_geom(model, side):
    """The collision box of the `<side>_foot` link."""
    body = model.body(f"{side}_foot").id
    ids = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
    if len(ids) != 1 or model.geom_type[ids[0]] != mujoco.mjtGeom.mjGEOM_BOX:
        sys.exit(f"{side}_foot: expected one box collision geom, found {ids}")
    return ids[0]


def sole_corners(data, model, g):
    """The four bottom corners of a foot box in world, projected on the floor (4 x 2)."""
    hx, hy, hz = model.geom_size[g]
    R = data.geom_xmat[g].reshape(3, 3)
    c = data.geom_xpos[g]
    pts = [c + R @ np.array([sx * hx, sy * hy, -hz]) for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    return np.array(pts)[:, :2]


def lowest_corner(data, model, g):
    """Height of the lowest bottom corner of a foot box above z = 0, m."""
    hx, hy, hz = model.geom_size[g]
    R = data.geom_xmat[g].reshape(3, 3)
    c = data.geom_xpos[g]
    return min(float((c + R @ np.array([sx * hx, sy * hy, -hz]))[2]) for sx in (1, -1) for sy in (1, -1))


def hull(points):
    """Convex hull, counter-clockwise (monotone chain)."""
    pts = sorted(map(tuple, points))
    if len(pts) < 3:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def margin(poly, p):
    """Signed distance from p to the edge of a CCW convex polygon, > 0 inside."""
    best = math.inf
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        e = b - a
        normal_in = np.array([-e[1], e[0]]) / np.linalg.norm(e)
        best = min(best, float(normal_in @ (p - a)))
    return best


def tilt_deg(data, body):
    """The angle between a body's z axis and the world's z axis, degrees."""
    return math.degrees(math.acos(max(-1.0, min(1.0, data.xmat[body][8]))))


def _cross(p, f):
    """Row-wise cross products of two k x 3 arrays (numpy's cross is slow for small arrays)."""
    return np.stack([p[:, 1] * f[:, 2] - p[:, 2] * f[:, 1], p[:, 2] * f[:, 0] - p[:, 0] * f[:, 2],
                     p[:, 0] * f[:, 1] - p[:, 1] * f[:, 0]], axis=1)


def contact_wrenches(model, data, floors, foot_of_geom):
    """The floor's contact forces on the robot, per foot: {side: [force (world, 3), moment about
    the world origin (3), contact count, points (k x 3), forces (k x 3)]}; contacts of the floor
    with other links under `other:<link>`. Also the set of self-contact link pairs."""
    pts = {s: [] for s in SOLES}
    frc = {s: [] for s in SOLES}
    pairs = set()
    f6 = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        g1, g2 = c.geom1, c.geom2
        if g1 not in floors and g2 not in floors:
            pairs.add(tuple(sorted((model.body(model.geom_bodyid[g1]).name, model.body(model.geom_bodyid[g2]).name))))
            continue
        if g1 in floors and g2 in floors:
            continue
        other = g2 if g1 in floors else g1
        side = foot_of_geom.get(other)
        mujoco.mj_contactForce(model, data, i, f6)
        frame = c.frame.reshape(3, 3)  # rows: normal, tangent1, tangent2 (world)
        f = frame.T @ f6[:3]  # force on geom2 by geom1, in world
        if g1 not in floors:
            f = -f  # make it the force on the robot
        if side is None:
            side = "other:" + model.body(model.geom_bodyid[other]).name
            pts.setdefault(side, [])
            frc.setdefault(side, [])
        pts[side].append(c.pos.copy())
        frc[side].append(f)
    out = {}
    for side in pts:
        if pts[side]:
            P, Fk = np.array(pts[side]), np.array(frc[side])
            out[side] = [Fk.sum(axis=0), _cross(P, Fk).sum(axis=0), len(P), P, Fk]
        else:
            out[side] = [np.zeros(3), np.zeros(3), 0, np.zeros((0, 3)), np.zeros((0, 3))]
    return out, pairs


class FastContacts:
    """contact_wrenches and sole_corners vectorised with numpy over all contacts at once, for the
    real-time simulated robot (the same sums in another order: equal to rounding)."""

    def __init__(self, model, floors, feet):
        self.model = model
        self.is_floor = np.zeros(model.ngeom, dtype=bool)
        self.is_floor[list(floors)] = True
        self.side_of_geom = np.full(model.ngeom, -1)
        for k, s in enumerate(SOLES):
            self.side_of_geom[feet[s]] = k
        self.feet = [feet[s] for s in SOLES]
        self.corners = {}
        for g in self.feet:
            hx, hy, hz = model.geom_size[g]
            self.corners[g] = np.array([[sx * hx, sy * hy, -hz] for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))])

    def wrenches(self, data):
        """(per sole: (force, moment about the world origin, loaded-contact count)), whether any
        other link touches the floor, whether any two links touch."""
        n = data.ncon
        zero = (np.zeros(3), np.zeros(3), 0)
        if n == 0:
            return [zero, zero], False, False
        con = data.contact
        g1, g2 = np.asarray(con.geom1), np.asarray(con.geom2)
        adr = np.asarray(con.efc_address)
        f1, f2 = self.is_floor[g1], self.is_floor[g2]
        self_touch = bool(np.any(~f1 & ~f2 & (adr >= 0)))
        sel = (f1 ^ f2) & (adr >= 0)
        if not np.any(sel):
            return [zero, zero], False, self_touch
        dim = np.asarray(con.dim)[sel]
        if np.any(dim < 3):
            raise RuntimeError("a floor contact without friction (condim < 3)")
        a = adr[sel]
        efc = data.efc_force
        local = np.stack([efc[a], efc[a + 1], efc[a + 2]], axis=1)
        frame = np.asarray(con.frame)[sel].reshape(-1, 3, 3)
        f = np.einsum("nij,ni->nj", frame, local)  # on geom2, by geom1, world
        f[~f1[sel]] *= -1.0  # on the robot
        other = np.where(f1[sel], g2[sel], g1[sel])
        side = self.side_of_geom[other]
        P = np.asarray(con.pos)[sel]
        M = np.stack([P[:, 1] * f[:, 2] - P[:, 2] * f[:, 1], P[:, 2] * f[:, 0] - P[:, 0] * f[:, 2],
                      P[:, 0] * f[:, 1] - P[:, 1] * f[:, 0]], axis=1)
        out = []
        for k in range(len(SOLES)):
            m = side == k
            out.append((f[m].sum(axis=0), M[m].sum(axis=0), int(m.sum())) if m.any() else zero)
        return out, bool(np.any(side < 0)), self_touch

    def foot_wrenches(self, model, data):
        """Per sole (SOLES order): the external force on its foot link and its moment about the
        world origin, from MuJoCo's cfrc_ext (the contact forces on the body, which it fills
        when an acceleration sensor is present): the same as wrenches() without the loop over
        contacts."""
        out = []
        for g in self.feet:
            b = model.geom_bodyid[g]
            c = data.subtree_com[model.body_rootid[b]]
            tau, F = data.cfrc_ext[b, :3], data.cfrc_ext[b, 3:]
            out.append((F.copy(), tau + np.array([c[1] * F[2] - c[2] * F[1], c[2] * F[0] - c[0] * F[2], c[0] * F[1] - c[1] * F[0]])))
        return out

    def sole(self, data, k):
        """The bottom corners of sole k's box in world, projected on the floor (4 x 2), CCW."""
        g = self.feet[k]
        R = data.geom_xmat[g].reshape(3, 3)
        return (data.geom_xpos[g] + self.corners[g] @ R.T)[:, :2]


def margin_fast(poly, p):
    """margin() vectorised: signed distance from p to the edge of a CCW convex polygon."""
    e = np.concatenate([poly[1:], poly[:1]]) - poly
    nrm = np.stack([-e[:, 1], e[:, 0]], axis=1) / np.hypot(e[:, 0], e[:, 1])[:, None]
    return float(np.min(np.einsum("ij,ij->i", nrm, p - poly)))

#!/usr/bin/env python3
"""graspmap vs MuJoCo on the same trials (issue «Speed»): the Barrett hand from
hands/barrett/barrett.urdf closing on the Large Diameter can (66 mm, 0.30 kg) on the table,
perfect data and the six 5 cm object-position errors, no hold test.

Both engines run the same phases: the hand starts where graspmap's controller starts it (the
"start" waypoint of `graspmap run --json`), moves along the approach vector to where graspmap
began closing (the "close" waypoint; graspmap stops there on a palm touch), then closes the three
proximal flexion joints at 1.5 rad/s with a 1.5 N·m stall torque until they stall
(|q̇| < 0.15 rad/s for 0.05 s) or 3 s pass. MuJoCo loads the URDF itself (its mimic joints
become equality constraints); the hand floats on a free joint welded to a mocap body, the
MuJoCo way of carrying a hand on an arm.

    python3 -m pip install mujoco          # only this script needs it
    python3 tools/mujoco_compare.py [--graspmap target/release/graspmap] [--dt 0.0041667 ...]

Prints, per engine and timestep, simulated seconds per wall second, wall ms per trial and the
fingers touching the can at the end of each trial, so the two engines' trials can be checked
for equivalence (graspmap: a `sweep` of the same 7 trials with `hold_test: false` on 1 thread, its human
reference and process start included, as a user would run it). docs/performance.md has the
table measured on the 2-core machine. The scene (object, fixtures, their friction) is read
from scenes/ and objects/; MuJoCo combines two frictions by their maximum, Rapier by their mean.

    python3 tools/mujoco_compare.py --converge [--traced] [--scenes large_diameter ...]

applies the criterion of `graspmap converge` to MuJoCo instead: every Barrett trial of the
default sweep (no hold test) at 2, 1, 0.5 and 0.25 ms (`--converge-dt`), its contacts at the
end of closing scored by `graspmap vf` against graspmap's human reference, a trial converged
when the fingers on the object and the VF counts are the same at every timestep and the VF
errors stay within 3 mm / 5 degrees; graspmap's own study of the same trials beside it. The
hand starts in graspmap's preshape and moves straight through graspmap's waypoints on a stiff
weld, or with `--traced` replays the wrist motion graspmap recorded (pose and velocity set
every step: approach, replans and the arm's compliance are graspmap's), and closes as graspmap
does (per finger to its preshape's target or a stall, then the TorqueSwitch: the distal joint
closes on alone; `--coupled` keeps the URDF's 1/3 coupling instead).
docs/convergence.md has the table.
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BETAS = [None, 0, 60, 120, 180, 240, 300]
BASE_T_PALM_Z = 0.0805  # hands/barrett/barrett.urdf: palm frame 80.5 mm above the base
FLEXION = ["f1_j2", "f2_j2", "f3_j2"]
DISTAL = ["f1_j3", "f2_j3", "f3_j3"]
DISTAL_TORQUE = 0.8  # hands/barrett/hand.json: clutches[].follower_torque_nm


def graspmap_trial(exe, scene, beta):
    """graspmap's own trial for one condition (`run --json`, no hold test): its waypoints,
    preshape and the object's true pose, which MuJoCo's trial reuses."""
    args = [exe, "run", "--scene", f"scenes/{scene}.json", "--hand", "barrett",
            "--no-hold", "--json"]
    if beta is not None:
        args += ["--object-error", f"5cm@{beta}deg"]
    return json.loads(subprocess.run(args, cwd=REPO, check=True, capture_output=True,
                                     text=True).stdout)


def graspmap_plan(exe, beta):
    """Start pose and closing point of graspmap's own Large Diameter trial."""
    t = graspmap_trial(exe, "large_diameter", beta)
    wp = {w["kind"]: w for w in t["execution"]["waypoints"]}
    return wp["start"], wp.get("close", wp["start"])


def quat_wxyz(xyzw):
    x, y, z, w = xyzw
    return np.array([w, x, y, z])


def rotate(q, v):
    w, x, y, z = q
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def rpy_quat(rpy):
    """URDF roll-pitch-yaw (fixed axes x, y, z) as a wxyz quaternion."""
    r, p, y = (a / 2.0 for a in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def urdf_body(path):
    """The one link of an object or fixture URDF (objects/*.urdf: primitives only): its
    collision shapes and inertial, and the friction of the JSON beside it."""
    import xml.etree.ElementTree as ET
    link = ET.parse(path).getroot().find("link")
    f3 = lambda e, k, dflt: [float(v) for v in e.get(k, dflt).split()] if e is not None else \
        [float(v) for v in dflt.split()]
    shapes = []
    for c in link.findall("collision"):
        o = c.find("origin")
        g = c.find("geometry")[0]
        if g.tag == "box":
            size = [v / 2.0 for v in f3(g, "size", "0 0 0")]
        elif g.tag == "cylinder":
            size = [float(g.get("radius")), float(g.get("length")) / 2.0, 0.0]
        elif g.tag == "sphere":
            size = [float(g.get("radius")), 0.0, 0.0]
        else:
            sys.exit(f"{path}: {g.tag} collision shapes are not supported by this script")
        shapes.append((g.tag, size, f3(o, "xyz", "0 0 0"), rpy_quat(f3(o, "rpy", "0 0 0"))))
    inertial = link.find("inertial")
    mass = com = inertia = None
    if inertial is not None:
        mass = float(inertial.find("mass").get("value"))
        com = f3(inertial.find("origin"), "xyz", "0 0 0")
        i = inertial.find("inertia")
        inertia = [float(i.get(k)) for k in ("ixx", "iyy", "izz")]
    friction = json.load(open(path[:-len(".urdf")] + ".json")).get("friction", 1.0)
    return shapes, mass, com, inertia, friction


def add_shapes(mujoco, body, shapes, friction):
    kinds = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
             "sphere": mujoco.mjtGeom.mjGEOM_SPHERE}
    for tag, size, pos, quat in shapes:
        g = body.add_geom()
        g.type = kinds[tag]
        g.size = size
        g.pos = pos
        g.quat = quat
        g.friction = [friction, 0.005, 0.0001]


def build_model(dt, scene="large_diameter", weld_timeconst=None, grasp_options=False):
    """The Barrett hand from its URDF, welded to a mocap body, over the scene's object (a free
    body named "object", frame = its URDF link frame = graspmap's object frame) and fixtures
    (static), all read from the scene JSON and the URDFs it names."""
    import mujoco
    urdf = open(os.path.join(REPO, "hands/barrett/barrett.urdf")).read()
    # A floating base: a carrier root (fused into the world) and a free joint to the base.
    urdf = urdf.replace(
        '<robot name="barrett_bh8_280">',
        '<robot name="barrett_bh8_280"><link name="carrier"/>'
        '<joint name="carrier_joint" type="floating"><parent link="carrier"/>'
        '<child link="base"/></joint>', 1)
    # Primitives only (no mesh paths), so the edited copy can live outside the hand folder:
    # nothing is ever written among the inputs.
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "barrett.urdf")
        with open(path, "w") as f:
            f.write(urdf)
        spec = mujoco.MjSpec.from_file(path)
    spec.option.timestep = dt
    # implicitfast integrates the velocity actuators' damping implicitly (MuJoCo's advice for
    # velocity control): with the default Euler the fingers' kv = 2 servo is unstable at
    # 4.17 ms (measured: no finger reached the can in 6 of 7 trials, none stalled in 3 s).
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    if grasp_options:
        # MuJoCo's advice for grasping: elliptic friction cones and a high impedance ratio
        # (less slip under a squeeze).
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.option.impratio = 10.0
    # The arm carries the hand's weight (graspmap's arm holds it with a 5000 N/m coupling).
    for b in spec.bodies:
        b.gravcomp = 1.0
    spec.option.gravity = [0, 0, -9.81]
    sc_path = os.path.join(REPO, "scenes", f"{scene}.json")
    sc = json.load(open(sc_path))
    wb = spec.worldbody
    for fx in sc.get("fixtures", []):
        shapes, _, _, _, mu = urdf_body(os.path.normpath(os.path.join(REPO, "scenes", fx["urdf"])))
        body = wb.add_body()
        body.pos = fx["pose"].get("xyz", [0, 0, 0])
        body.quat = rpy_quat(fx["pose"].get("rpy", [0, 0, 0]))
        add_shapes(mujoco, body, shapes, mu)
    shapes, mass, com, inertia, mu = urdf_body(
        os.path.normpath(os.path.join(REPO, "scenes", sc["object"]["urdf"])))
    obj = wb.add_body()
    obj.name = "object"
    obj.pos = sc["object"]["pose"].get("xyz", [0, 0, 0])
    obj.quat = rpy_quat(sc["object"]["pose"].get("rpy", [0, 0, 0]))
    obj.add_freejoint()
    obj.explicitinertial = True
    obj.mass, obj.ipos, obj.inertia = mass, com, inertia
    add_shapes(mujoco, obj, shapes, mu)
    target = wb.add_body()
    target.name = "target"
    target.mocap = True
    weld = spec.add_equality()
    weld.type = mujoco.mjtEq.mjEQ_WELD
    weld.name1 = "base"
    weld.name2 = "target"
    weld.objtype = mujoco.mjtObj.mjOBJ_BODY
    if weld_timeconst is not None:
        # MuJoCo's default weld (time constant 20 ms) lets the hand lag the mocap body by
        # 10 mm at 0.15 m/s and overshoot when it stops; 4 ms (2 x 2 ms, the floor MuJoCo
        # applies at the coarsest timestep here) follows within about 1 mm.
        weld.solref = [weld_timeconst, 1.0]
    def velocity_servo(joint, torque):
        a = spec.add_actuator()
        a.name = joint
        a.target = joint
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_velocity(kv=2.0)
        a.forcelimited = True
        a.forcerange = [-torque, torque]

    for j in FLEXION:
        velocity_servo(j, 1.5)
    for j in DISTAL:
        # The TorqueSwitch (hands/barrett/hand.json "clutches"): once a proximal link is
        # blocked its distal joint closes on alone, 1.0 rad/s at up to 0.8 N·m. Inert (a zero
        # force range) until `Closing` releases it; the URDF mimic (an equality) couples it before.
        velocity_servo(j, DISTAL_TORQUE)
    a = spec.add_actuator()
    a.name = "spread"
    a.target = "f1_j1"
    a.trntype = mujoco.mjtTrn.mjTRN_JOINT
    a.set_to_position(kp=20.0, kv=0.5)
    m = spec.compile()
    for j in DISTAL:  # a zero range does not compile; set after
        m.actuator_forcerange[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j)] = [0.0, 0.0]
    return m


def set_preshape(m, d, joints):
    """Start the hand in graspmap's preshape (`execution.preshape_joints`), the URDF's mimics
    (equalities in MuJoCo) satisfied: f2's spread follows f1's, each distal joint a third of
    its proximal one; the spread servo holds it."""
    import mujoco
    spread = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "spread")
    for name, q in joints:
        mimics = {"f1_j1": [("f2_j1", 1.0)]}.get(name, [(name[:3] + "j3", 0.333333)])
        for jn, k in [(name, 1.0)] + mimics:
            d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, jn)]] = k * q
        if name == "f1_j1":
            d.ctrl[spread] = q


def mujoco_trial(m, start, close, with_contacts=False, waypoints=None, preshape=None,
                 targets=None, clutch=True):
    """Approach at 0.15 m/s through graspmap's waypoints (start ... close) with the hand in its
    preshape, then close the three flexion joints until they stall or 3 s pass."""
    import mujoco
    d = mujoco.MjData(m)
    obj_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
    waypoints = waypoints or [start, close]
    poses = []
    for w in waypoints:
        q = quat_wxyz(w["orientation_xyzw"])
        poses.append((np.array(w["position"]) + rotate(q, np.array([0, 0, -BASE_T_PALM_Z])), q))
    p0, q0 = poses[0]
    free = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "carrier_joint")]
    d.qpos[free:free + 3] = p0
    d.qpos[free + 3:free + 7] = q0
    set_preshape(m, d, preshape or [])
    d.mocap_pos[0] = p0
    d.mocap_quat[0] = q0
    mujoco.mj_forward(m, d)
    dt = m.opt.timestep
    steps = 0
    for (pa, qa), (pb, qb) in zip(poses, poses[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(pb - pa) / (0.15 * dt))))
        for k in range(1, n + 1):
            d.mocap_pos[0] = pa + (pb - pa) * (k / n)
            qk = qa + (qb - qa) * (k / n)
            d.mocap_quat[0] = qk / np.linalg.norm(qk)
            mujoco.mj_step(m, d)
            steps += 1
    # Close until stall or 3 s.
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j) for j in FLEXION]
    dofs = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in FLEXION]
    d.ctrl[ids] = 1.5
    obj_at_close = d.xpos[obj_id].copy()
    qadr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in FLEXION]
    still, t = 0.0, 0.0
    # With targets (--converge): graspmap's own closing, TorqueSwitch included; without (the
    # timing comparison): all three proximal joints until they all stall.
    closing = Closing(m, d, targets, clutch) if targets is not None else None
    while t < 3.0:
        mujoco.mj_step(m, d)
        steps += 1
        t += dt
        if closing is not None:
            if closing.step_done():
                break
            continue
        still = still + dt if np.all(np.abs(d.qvel[dofs]) < 0.15) and t > 0.1 else 0.0
        if still >= 0.05:
            break
    if closing is not None:
        closing.restore()
    # Which real fingers touch the object at the end (fixed links are fused into their parents:
    # f1_* / f2_* / f3_* are the fingers, anything else of the hand is the palm).
    fingers = set()
    for i in range(d.ncon):
        c = d.contact[i]
        b = (m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2])
        if obj_id in b and 0 not in b:
            other = m.body(b[1] if b[0] == obj_id else b[0]).name
            fingers.add(other[:2] if other[:2] in ("f1", "f2", "f3") else "palm")
    finite = bool(np.all(np.isfinite(d.qpos)))
    if not with_contacts:
        return steps * dt, "+".join(sorted(fingers)) or "-", finite
    return (steps * dt, "+".join(sorted(fingers)) or "-", finite, contact_set(m, d),
            float(np.linalg.norm(d.xpos[obj_id] - obj_at_close)))


class Closing:
    """graspmap's closing of the Barrett hand (SPEC §3 step 6, src/sim/close.rs): each proximal
    joint closes at 1.5 rad/s with a 1.5 N·m stall torque until it reaches its target or stalls
    (less than 0.15 rad/s of progress over 0.05 s, after 0.1 s); a stalled proximal joint is held
    there (the worm drive) and its distal joint, released from the 1/3 coupling, closes on
    alone until it stalls or reaches its limit. Done when every drive is."""

    def __init__(self, m, d, targets, clutch=True):
        import mujoco
        jid = lambda j: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        aid = lambda j: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j)
        self.m, self.d = m, d
        self.eq = {m.eq_obj1id[i]: i for i in range(m.neq) if m.eq_type[i] == mujoco.mjtEq.mjEQ_JOINT}
        self.drives = []
        for j, dj in zip(FLEXION, DISTAL):
            self.drives.append({"a": aid(j), "q": m.jnt_qposadr[jid(j)], "target": targets.get(j, np.inf),
                                "distal": dj if clutch else None, "done": False, "t0": d.time,
                                "anchor": None})
            d.ctrl[aid(j)] = 1.5
            d.ctrl[aid(dj)] = 0.0
        self.jid, self.aid = jid, aid
        self.ranges = m.jnt_range.copy()
        self.forceranges = m.actuator_forcerange.copy()

    def restore(self):
        """Undo what the breakaways changed in the model (pinned joint ranges, released distal
        drives): it is reused for the next trial."""
        self.m.jnt_range[:] = self.ranges
        self.m.actuator_forcerange[:] = self.forceranges

    def step_done(self):
        d, m = self.d, self.m
        new = []
        for dr in self.drives:
            if dr["done"]:
                continue
            q = d.qpos[dr["q"]]
            if q >= dr["target"] - 2e-3:
                dr["done"] = True
                d.ctrl[dr["a"]] = 0.0
                continue
            if dr["anchor"] is None or abs(q - dr["anchor"][1]) > 0.15 * 0.05 or d.time - dr["t0"] < 0.1:
                dr["anchor"] = (d.time, q)
            if d.time - dr["anchor"][0] >= 0.05:
                dr["done"] = True
                d.ctrl[dr["a"]] = 0.0
                if dr.get("distal"):
                    new.append(dr)
        for dr in new:
            # Breakaway: the proximal joint holds (its range pinned at its angle, as graspmap
            # pins its limits), the distal closes on alone.
            jp = self.jid(FLEXION[DISTAL.index(dr["distal"])])
            m.jnt_range[jp] = [d.qpos[dr["q"]], d.qpos[dr["q"]]]
            jd = self.jid(dr["distal"])
            d.eq_active[self.eq[jd]] = 0
            ad = self.aid(dr["distal"])
            m.actuator_forcerange[ad] = [-DISTAL_TORQUE, DISTAL_TORQUE]
            d.ctrl[ad] = 1.0
            self.drives.append({"a": ad, "q": m.jnt_qposadr[jd], "target": m.jnt_range[jd][1],
                                "distal": None, "done": False, "t0": d.time, "anchor": None})
        return all(dr["done"] for dr in self.drives)


def mujoco_traced_trial(m, trial, targets, clutch=True):
    """The same trial under graspmap's own wrist motion: the hand base replays the wrist pose
    graspmap recorded (`run --json` trace, interpolated), so approach, replans and the arm's
    compliance are graspmap's and only the fingers and the object are MuJoCo's; the fingers
    start closing when graspmap's did and close as graspmap's do (`Closing`)."""
    import mujoco
    d = mujoco.MjData(m)
    obj_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
    tr = trial["trace"]
    ts = np.array([k["joints"]["t"] for k in tr])
    ps = np.array([k["wrist"] for k in tr])
    qs = np.array([quat_wxyz(k["wrist_xyzw"]) for k in tr])

    def wrist(t):
        i = int(np.clip(np.searchsorted(ts, t) - 1, 0, len(ts) - 2))
        u = float(np.clip((t - ts[i]) / (ts[i + 1] - ts[i]), 0.0, 1.0))
        q = qs[i] + (qs[i + 1] - qs[i]) * u
        return ps[i] + (ps[i + 1] - ps[i]) * u, q / np.linalg.norm(q)

    p0, q0 = wrist(0.0)
    free = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "carrier_joint")]
    d.qpos[free:free + 3] = p0
    d.qpos[free + 3:free + 7] = q0
    set_preshape(m, d, trial["execution"]["preshape_joints"])
    d.mocap_pos[0], d.mocap_quat[0] = p0, q0
    mujoco.mj_forward(m, d)
    t_close = {w["kind"]: w for w in trial["execution"]["waypoints"]}["close"]["t"]
    dt, t, obj_at_close, closing = m.opt.timestep, 0.0, None, None
    fdof = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "carrier_joint")]
    while t < t_close + 3.0:
        # The hand base replays graspmap's wrist exactly (pose and velocity set every step,
        # the mocap weld kept on it): graspmap's trace already holds the arm's compliance, and
        # MuJoCo's default weld lags 10 mm at 0.15 m/s.
        (pa, qa), (pb, qb) = wrist(t), wrist(t + dt)
        d.mocap_pos[0], d.mocap_quat[0] = pa, qa
        d.qpos[free:free + 3], d.qpos[free + 3:free + 7] = pa, qa
        dq = np.zeros(4)
        mujoco.mju_mulQuat(dq, qb, np.array([qa[0], -qa[1], -qa[2], -qa[3]]))
        w_world = np.zeros(3)
        mujoco.mju_quat2Vel(w_world, dq, dt)
        d.qvel[fdof:fdof + 3] = (pb - pa) / dt
        d.qvel[fdof + 3:fdof + 6] = rotate(np.array([qa[0], -qa[1], -qa[2], -qa[3]]), w_world)
        if closing is None and t >= t_close:
            closing, obj_at_close = Closing(m, d, targets, clutch), d.xpos[obj_id].copy()
        mujoco.mj_step(m, d)
        t += dt
        if closing is not None and closing.step_done():
            break
    if closing is not None:
        closing.restore()
    fingers = sorted(f["finger"] for f in contact_set(m, d)["fingers"])
    return ("+".join(fingers) or "-", bool(np.all(np.isfinite(d.qpos))), contact_set(m, d),
            float(np.linalg.norm(d.xpos[obj_id] - obj_at_close)))


def contact_set(m, d):
    """The hand's contacts on the object at this instant as graspmap's contact-set JSON
    (docs/contact-set.md): in the object's frame now, one patch per body — the midpoint of the
    farthest pair of its contact points, their mean normal (hand into object), summed normal
    force."""
    import mujoco
    obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
    x, r = d.xpos[obj], d.xmat[obj].reshape(3, 3)
    per_body = {}
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
        if obj not in (b1, b2) or 0 in (b1, b2):
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        if f6[0] <= 0.0:
            continue
        n = np.array(c.frame[:3])  # from geom1 to geom2
        if b1 == obj:
            n, other = -n, b2
        else:
            other = b1
        name = m.body(other).name
        finger = name[:2] if name[:2] in ("f1", "f2", "f3") else "palm"
        per_body.setdefault((finger, name), []).append((r.T @ (c.pos - x), r.T @ n, f6[0]))
    fingers = {}
    for (finger, _), pts in sorted(per_body.items()):
        ps = [p for p, _, _ in pts]
        far = max(((a, b) for a in ps for b in ps), key=lambda ab: np.linalg.norm(ab[0] - ab[1]))
        nrm = sum(n for _, n, _ in pts)
        fingers.setdefault(finger, []).append({
            "position": list(map(float, (far[0] + far[1]) / 2)),
            "normal": list(map(float, nrm / np.linalg.norm(nrm))),
            "force": float(sum(f for _, _, f in pts))})
    return {"version": 1, "frame": "MuJoCo object body frame at the end of closing, m",
            "fingers": [{"finger": k, "contacts": v} for k, v in sorted(fingers.items())]}


def graspmap_sweep(exe, dt):
    spec = {"version": 1, "name": "mujoco_compare", "hands": ["barrett"],
            "scenes": ["large_diameter"], "include_no_error": True, "rho_m": [0.05],
            "directions": 6, "hold_test": False, "params": {"dt": dt}}
    with tempfile.TemporaryDirectory() as d:
        sp = os.path.join(d, "spec.json")
        json.dump(spec, open(sp, "w"))
        t0 = time.perf_counter()
        subprocess.run([exe, "sweep", sp, "--threads", "1", "--no-logs", "--out",
                        os.path.join(d, "out")], cwd=REPO, check=True, capture_output=True)
        wall = time.perf_counter() - t0
        rows = list(csv.DictReader(open(os.path.join(d, "out", "trials.csv"))))
        sim = sum(float(r["sim_time_s"]) for r in rows)
        fingers = [(r["fingers"] or "-").replace(";", "+") for r in rows]
    return sim, wall, fingers


def vf_score(exe, cs, human_cs):
    """graspmap's own VF evaluation (`graspmap vf --against`) of a contact set."""
    with tempfile.TemporaryDirectory() as d:
        a, b = os.path.join(d, "robot.json"), os.path.join(d, "human.json")
        json.dump(cs, open(a, "w"))
        json.dump(human_cs, open(b, "w"))
        out = subprocess.run([exe, "vf", a, "--against", b, "--json"], cwd=REPO,
                             capture_output=True, text=True)
    if out.returncode != 0:  # no contact: nothing to score
        return None
    c = json.loads(out.stdout)["comparison"]
    return c["robot_vfs"], c["human_vfs"], c["position_error_mm"], c["orientation_error_deg"]


def graspmap_converge(exe, scenes):
    """graspmap's convergence study of the same trials (no hold test, as here)."""
    spec = {"version": 1, "name": "mujoco_converge", "hands": ["barrett"], "scenes": scenes,
            "include_no_error": True, "rho_m": [0.05], "directions": 6, "hold_test": False}
    with tempfile.TemporaryDirectory() as d:
        sp, js = os.path.join(d, "spec.json"), os.path.join(d, "study.json")
        json.dump(spec, open(sp, "w"))
        # Exit 1 means "not every trial converged"; the JSON is written either way.
        out = subprocess.run([exe, "converge", sp, "--json", js], cwd=REPO, capture_output=True,
                             text=True)
        if not os.path.exists(js):
            sys.exit(f"graspmap converge failed: {out.stderr}")
        study = json.load(open(js))["study"]
    rows = {}
    for r in study["rows"]:
        cls = ["+".join(sorted(c["fingers"])) + f" {c['vfs'][0]}/{c['vfs'][1]}"
               if c["fingers"] else "-" for c in r["classes"]]
        rows[r["id"]] = (cls, r["position_spread_mm"], r["orientation_spread_deg"],
                         r["converged"])
    return rows


def verdict(runs):
    """graspmap's criterion over one trial's settings: the same class (fingers on the object,
    VF counts) at each and VF errors within 3 mm / 5 degrees; a trial that touches at no setting
    keeps its class (as in graspmap's study). Returns (converged, spread mm, spread deg)."""
    cls = [f"{f} {v[0]}/{v[1]}" if v else f for f, v, _ in runs]
    errs = [(v[2], v[3]) for _, v, _ in runs if v]
    full = len(errs) == len(runs)
    ps = max(e[0] for e in errs) - min(e[0] for e in errs) if full else None
    os_ = max(e[1] for e in errs) - min(e[1] for e in errs) if full else None
    return len(set(cls)) == 1 and (not errs or (full and ps < 3.0 and os_ < 5.0)), ps, os_


def converge(a):
    """Is a trial's grasp the same when MuJoCo's timestep is halved? The criterion of
    graspmap's convergence study (docs/convergence.md) on every Barrett trial of the default
    sweep but the hold test: the same fingers on the object and VF counts at every timestep,
    VF errors within 3 mm / 5 degrees. Prints MuJoCo's rows and graspmap's for the same trials."""
    import mujoco
    dts = " · ".join(f"{dt * 1e3:g}" for dt in a.converge_dt)
    print(f"MuJoCo {mujoco.__version__} at {dts} ms; graspmap at its defaults, dt/2, dt/4 and "
          "2x iterations; Barrett, no hold test")
    print("| trial | MuJoCo: fingers on the object, robot / human VFs | MuJoCo: VF error mm / ° "
          "at each dt | MuJoCo: spread mm / ° | MuJoCo: object moved while closing, mm | MuJoCo "
          "converged | graspmap: class | graspmap: spread mm / ° | graspmap converged |")
    print("|---|---|---|---|---|---|---|---|---|")
    g_rows = graspmap_converge(a.graspmap, a.scenes)
    preshapes = json.load(open(os.path.join(REPO, "hands/barrett/preshapes.json")))["preshapes"]
    n_m = n_g = n_both = n = 0
    grasped = []
    for scene in a.scenes:
        models = [build_model(dt, scene, weld_timeconst=0.004, grasp_options=a.elliptic)
                  for dt in a.converge_dt]
        human = json.loads(subprocess.run(
            [a.graspmap, "run", "--scene", f"scenes/{scene}.json", "--hand", "human", "--json"],
            cwd=REPO, check=True, capture_output=True, text=True).stdout)["contact_set"]
        for b in BETAS:
            t = graspmap_trial(a.graspmap, scene, b)
            wps = t["execution"]["waypoints"]
            targets = {c["joint"]: c["target"] for c in preshapes[t["execution"]["preshape"]]["close"]}
            runs = []
            for m in models:
                if a.traced:
                    fingers, finite, cs, moved = mujoco_traced_trial(m, t, targets,
                                                                     not a.coupled)
                else:
                    _, fingers, finite, cs, moved = mujoco_trial(
                        m, None, None, True, waypoints=wps,
                        preshape=t["execution"]["preshape_joints"], targets=targets,
                        clutch=not a.coupled)
                v = vf_score(a.graspmap, cs, human) if finite and cs["fingers"] else None
                runs.append((fingers if finite else "NON-FINITE", v, moved))
            cls = [f"{f} {v[0]}/{v[1]}" if v else f for f, v, _ in runs]
            conv, ps, os_ = verdict(runs)
            same = len(set(cls)) == 1
            cond = "none" if b is None else f"rho50mm_beta{b}deg"
            g_cls, g_ps, g_os, g_conv = g_rows[f"barrett/{scene}/{cond}/r0"]
            n += 1
            n_m += conv
            n_g += g_conv
            n_both += conv and g_conv
            # Trials both engines grasp (a finger on the object at every setting): the ones
            # where the criterion says something about the contact physics.
            if all(v for _, v, _ in runs) and "-" not in g_cls:
                grasped.append((conv, g_conv, verdict(runs[1:])[0] if len(runs) > 2 else conv))
            name = f"{scene} " + ("perfect data" if b is None else f"5 cm / {b}°")
            cl = cls[0] + " at all" if same else " · ".join(cls)
            er = " · ".join(f"{v[2]:.1f} / {v[3]:.1f}" if v else "-" for _, v, _ in runs)
            sp = f"{ps:.1f} / {os_:.1f}" if ps is not None else "-"
            mv = " · ".join(f"{mo * 1e3:.1f}" for _, _, mo in runs)
            gcl = g_cls[0] + " at all" if len(set(g_cls)) == 1 else " · ".join(g_cls)
            gsp = "-" if g_ps is None or g_ps != g_ps else f"{g_ps:.1f} / {g_os:.1f}"
            print(f"| {name} | {cl} | {er} | {sp} | {mv} | {'yes' if conv else 'no'} | {gcl} "
                  f"| {gsp} | {'yes' if g_conv else 'no'} |", flush=True)
    print(f"converged: MuJoCo {n_m} of {n}, graspmap {n_g} of {n}, both {n_both}")
    print(f"of the {len(grasped)} trials both engines grasp at every setting: MuJoCo "
          f"{sum(g[0] for g in grasped)} converge ({sum(g[2] for g in grasped)} over its finer "
          f"{len(a.converge_dt) - 1} timesteps only), graspmap {sum(g[1] for g in grasped)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--graspmap", default=os.path.join(REPO, "target/release/graspmap"))
    ap.add_argument("--dt", type=float, nargs="*", default=[1 / 240, 1 / 500, 1 / 1000])
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds (median taken)")
    ap.add_argument("--graspmap-dt", type=float, nargs="*", default=[1 / 480, 1 / 240],
                    help="graspmap timesteps (its default is 1/480 s)")
    ap.add_argument("--converge", action="store_true",
                    help="instead of timing: the convergence criterion of `graspmap converge` "
                         "applied to MuJoCo's trials over --converge-dt, and graspmap's own study "
                         "of the same trials")
    ap.add_argument("--converge-dt", type=float, nargs="*",
                    default=[1 / 500, 1 / 1000, 1 / 2000, 1 / 4000])
    ap.add_argument("--traced", action="store_true",
                    help="with --converge: MuJoCo's wrist follows graspmap's recorded wrist "
                         "motion (approach, replans, the arm's compliance) instead of a straight "
                         "move through graspmap's waypoints")
    ap.add_argument("--coupled", action="store_true",
                    help="with --converge: no TorqueSwitch, each distal joint stays coupled 1/3 "
                         "to its proximal one (the URDF mimic) throughout")
    ap.add_argument("--elliptic", action="store_true",
                    help="with --converge: elliptic friction cones and impratio 10 (MuJoCo's "
                         "advice for grasping) instead of its defaults")
    ap.add_argument("--scenes", nargs="*", default=["large_diameter", "small_diameter",
                    "abducted_thumb", "pinch", "power_sphere", "precision_disc"])
    a = ap.parse_args()
    try:
        import mujoco
    except ImportError:
        sys.exit("this script needs MuJoCo: python3 -m pip install mujoco")
    if a.converge:
        converge(a)
        return
    plans = [graspmap_plan(a.graspmap, b) for b in BETAS]
    res = {}
    for _ in range(a.rounds):
        for dt in a.dt:
            m = build_model(dt)
            t0 = time.perf_counter()
            out = [mujoco_trial(m, s, c) for s, c in plans]
            wall = time.perf_counter() - t0
            sim = sum(o[0] for o in out)
            res.setdefault(("mujoco " + mujoco.__version__, dt), []).append(
                (sim, wall, [o[1] for o in out], all(o[2] for o in out)))
        for dt in a.graspmap_dt:
            sim, wall, fingers = graspmap_sweep(a.graspmap, dt)
            res.setdefault(("graspmap", dt), []).append((sim, wall, fingers, True))
    print(f"| engine | dt | sim s per wall s | wall ms per trial | notes |")
    print("|---|---|---|---|---|")
    for (eng, dt), runs in res.items():
        runs.sort(key=lambda r: r[1])
        sim, wall, contacts, finite = runs[len(runs) // 2]
        note = "fingers on the can at the end: " + " ".join(contacts)
        if eng == "graspmap":
            note += " (sweep, 1 thread, human reference + process start included)"
        if not finite:
            note += "; NON-FINITE state"
        print(f"| {eng} | {dt * 1e3:.2f} ms | {sim / wall:.1f} | {wall / len(BETAS) * 1e3:.1f} | {note} |")


if __name__ == "__main__":
    main()

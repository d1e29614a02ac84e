#!/usr/bin/env python3
"""graspmap vs MuJoCo on the same trials (issue «Speed»): the Barrett hand from
hands/barrett/barrett.urdf closing on the Large Diameter can (66 mm, 0.30 kg) on the table,
perfect data and the six 5 cm object-position errors, no hold test.

Both engines run the same phases: the hand starts where graspmap's controller starts it (the
"start" waypoint of `graspmap run --json`), moves along the approach vector to where graspmap
began closing (the "close" waypoint; graspmap stops there on a palm touch), then closes as
graspmap does (`Closing`: the Wrap preshape's three proximal joints at 1.5 rad/s with a 1.5 N·m
stall torque, each until it stalls — less than 0.15 rad/s of progress over 0.05 s — then the
TorqueSwitch) or 5 s pass. MuJoCo loads the URDF itself (its mimic joints become equality
constraints); the hand floats on a free joint welded to a mocap body, the MuJoCo way of
carrying a hand on an arm.

    python3 -m pip install mujoco          # only this script needs it
    python3 tools/mujoco_compare.py [--graspmap target/release/graspmap] [--dt 0.0041667 ...]

Prints, per engine and timestep, simulated seconds per wall second, wall ms per trial and the
fingers touching the can at the end of each trial, so the two engines' trials can be checked
for equivalence (graspmap: a `sweep` of the same 7 trials with `hold_test: false` on 1 thread, its human
reference and process start included, as a user would run it). docs/performance.md has the
table measured on the 2-core machine. The scene (object, fixtures, their friction) is read
from scenes/ and objects/; MuJoCo combines two frictions by their maximum, Rapier by their mean.

    python3 tools/mujoco_compare.py --converge [--traced] [--hand karlsruhe] [--scenes ...]

applies the criterion of `graspmap converge` to MuJoCo instead: every trial of the hand
(hands/NAME/: URDF, hand.json, preshapes.json) in the default sweep (no hold test) at 2, 1,
0.5 and 0.25 ms (`--converge-dt`), its contacts at the end of closing scored by `graspmap vf`
against graspmap's human reference, a trial converged when the fingers on the object and the
VF counts are the same at every timestep and the VF errors stay within 3 mm / 5 degrees;
graspmap's own study of the same trials beside it. The hand starts in graspmap's preshape
and moves straight through graspmap's waypoints on a stiff weld, or with `--traced` replays
the wrist motion graspmap recorded (pose and velocity set every step: approach, replans and
the arm's compliance are graspmap's), and closes as graspmap does (`Closing`; `--coupled`
keeps the Barrett's 1/3 distal coupling throughout instead of its TorqueSwitch).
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
CLOSE_TIMEOUT_S = 5.0  # graspmap's close_timeout_s


def graspmap_trial(exe, scene, beta, hand="barrett"):
    """graspmap's own trial for one condition (`run --json`, no hold test): its waypoints,
    preshape, trace and the object's true pose, which MuJoCo's trial reuses."""
    args = [exe, "run", "--scene", f"scenes/{scene}.json", "--hand", hand, "--no-hold", "--json"]
    if beta is not None:
        args += ["--object-error", f"5cm@{beta}deg"]
    return json.loads(subprocess.run(args, cwd=REPO, check=True, capture_output=True,
                                     text=True).stdout)


def quat_wxyz(xyzw):
    x, y, z, w = xyzw
    return np.array([w, x, y, z])


def conj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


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


class Hand:
    """A hand folder (hands/NAME/: the URDF, hand.json, preshapes.json) as the replica needs it:
    actuated joints and their limits, the URDF's mimics, gains, clutches, which link belongs to
    which real finger."""

    def __init__(self, name):
        import xml.etree.ElementTree as ET
        folder = os.path.join(REPO, "hands", name)
        self.json = json.load(open(os.path.join(folder, "hand.json")))
        self.urdf = os.path.join(folder, self.json["urdf"])
        self.preshapes = json.load(open(os.path.join(folder, "preshapes.json")))["preshapes"]
        root = ET.parse(self.urdf).getroot()
        self.limits, self.mimics, children = {}, {}, set()
        for j in root.findall("joint"):
            children.add(j.find("child").get("link"))
            lim = j.find("limit")
            if lim is not None:
                self.limits[j.get("name")] = {k: float(lim.get(k, "0"))
                                              for k in ("lower", "upper", "effort", "velocity")}
            mim = j.find("mimic")
            if mim is not None:
                self.mimics[j.get("name")] = (mim.get("joint"), float(mim.get("multiplier", "1")),
                                              float(mim.get("offset", "0")))
        self.root = next(link.get("name") for link in root.findall("link")
                         if link.get("name") not in children)
        self.actuated = [j for j in self.limits if j not in self.mimics]
        self.clutches = self.json.get("clutches", [])
        self.finger_of = {link: f for f, links in self.json["fingers"].items() for link in links}

    def gain(self, joint, key):
        return self.json.get("joint_gains", {}).get(joint, {}).get(key, self.json["gains"][key])

    def finger(self, body):
        """The real finger of a MuJoCo body (fixed links are fused into their parents)."""
        return self.finger_of.get(body, "palm")


def build_model(dt, scene="large_diameter", weld_timeconst=None, grasp_options=False,
                hand=None, hand_friction=None):
    """The hand from its URDF, welded to a mocap body, over the scene's object (a free body
    named "object", frame = its URDF link frame = graspmap's object frame) and fixtures
    (static), all read from the scene JSON and the URDFs it names. Every actuated joint has a
    position servo with the hand's hold gains (hand.json), which `Closing` turns into the
    closing synergy's velocity drive; each clutch follower a velocity drive, inert until its
    breakaway."""
    import mujoco
    import re
    hand = hand or Hand("barrett")
    urdf = open(hand.urdf).read()
    # A floating base: a carrier root (fused into the world) and a free joint to the hand's root.
    urdf = re.sub(r"(<robot[^>]*>)", r'\1<link name="carrier"/><joint name="carrier_joint" '
                  r'type="floating"><parent link="carrier"/><child link="' + hand.root +
                  r'"/></joint>', urdf, count=1)
    # Primitives only (no mesh paths), so the edited copy can live outside the hand folder:
    # nothing is ever written among the inputs.
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "hand.urdf")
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
    if hand_friction is not None:  # the URDF's geoms, before the scene's are added
        for g in spec.geoms:
            g.friction = [hand_friction, 0.005, 0.0001]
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
    weld.name1 = hand.root
    weld.name2 = "target"
    weld.objtype = mujoco.mjtObj.mjOBJ_BODY
    if weld_timeconst is not None:
        # MuJoCo's default weld (time constant 20 ms) lets the hand lag the mocap body by
        # 10 mm at 0.15 m/s and overshoot when it stops; 4 ms (2 x 2 ms, the floor MuJoCo
        # applies at the coarsest timestep here) follows within about 1 mm.
        weld.solref = [weld_timeconst, 1.0]
    for j in hand.actuated:
        a = spec.add_actuator()
        a.name = j
        a.target = j
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=hand.gain(j, "hold_stiffness"), kv=hand.gain(j, "hold_damping"))
        a.forcelimited = True
        eff = max(hand.limits[j]["effort"], 1e-3)
        a.forcerange = [-eff, eff]
    for c in hand.clutches:
        # The TorqueSwitch (hand.json "clutches"): once its leader is blocked the follower
        # closes on alone. Inert (a zero force range, set below) until `Closing` releases it;
        # the URDF mimic (an equality) couples it before.
        a = spec.add_actuator()
        a.name = c["follower"]
        a.target = c["follower"]
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_velocity(kv=hand.gain(c["follower"], "close_damping"))
        a.forcelimited = True
        a.forcerange = [-c["follower_torque_nm"], c["follower_torque_nm"]]
    m = spec.compile()
    for c in hand.clutches:  # a zero range does not compile; set after
        m.actuator_forcerange[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, c["follower"])] = 0.0
    return m


def set_preshape(m, d, hand, joints):
    """Start the hand in graspmap's preshape (`execution.preshape_joints`), its URDF mimics
    (equalities in MuJoCo) satisfied, every actuated joint's servo holding where it starts."""
    import mujoco
    qadr = lambda j: m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)]
    for name, q in joints:
        d.qpos[qadr(name)] = q
    for j, (src, k, off) in hand.mimics.items():
        d.qpos[qadr(j)] = k * d.qpos[qadr(src)] + off
    for j in hand.actuated:
        d.ctrl[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j)] = d.qpos[qadr(j)]


def palm_to_base(trial):
    """The hand base in the palm frame, from graspmap's own trial: its "start" waypoint is a
    palm pose, its trace holds the base (wrist) pose at the same instant."""
    start = {w["kind"]: w for w in trial["execution"]["waypoints"]}["start"]
    k = min(trial["trace"], key=lambda k: abs(k["joints"]["t"] - start["t"]))
    q = quat_wxyz(start["orientation_xyzw"])
    return rotate(conj(q), np.array(k["wrist"]) - np.array(start["position"]))


def mujoco_trial(m, hand, trial, close_cmds, clutch=True):
    """Approach at 0.15 m/s straight through graspmap's waypoints (start ... close) on the
    mocap weld with the hand in its preshape, then close as graspmap does (`Closing`).
    Returns (simulated s, fingers on the object, finite, contact set, object moved while
    closing in m)."""
    import mujoco
    off = palm_to_base(trial)
    poses = []
    for w in trial["execution"]["waypoints"]:
        q = quat_wxyz(w["orientation_xyzw"])
        poses.append((np.array(w["position"]) + rotate(q, off), q))
    d, obj_id = start_hand(m, hand, trial, *poses[0])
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
    obj_at_close = d.xpos[obj_id].copy()
    closing = Closing(m, d, hand, close_cmds, clutch)
    t = 0.0
    while t < CLOSE_TIMEOUT_S:
        mujoco.mj_step(m, d)
        steps += 1
        t += dt
        if closing.step_done():
            break
    return finish(m, d, hand, closing, steps * dt, obj_id, obj_at_close)


def start_hand(m, hand, trial, p0, q0):
    """A fresh state with the hand base at (p0, q0), the mocap body on it, the hand in
    graspmap's preshape. Returns (data, the object's body id)."""
    import mujoco
    d = mujoco.MjData(m)
    free = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "carrier_joint")]
    d.qpos[free:free + 3] = p0
    d.qpos[free + 3:free + 7] = q0
    set_preshape(m, d, hand, trial["execution"]["preshape_joints"])
    d.mocap_pos[0], d.mocap_quat[0] = p0, q0
    mujoco.mj_forward(m, d)
    return d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")


def finish(m, d, hand, closing, sim_s, obj_id, obj_at_close):
    """Put the model back and read the trial: (simulated s, fingers on the object, finite,
    contact set, object moved while closing in m)."""
    if closing is not None:
        closing.restore()
    cs = contact_set(m, d, hand)
    fingers = "+".join(sorted(f["finger"] for f in cs["fingers"])) or "-"
    moved = float(np.linalg.norm(d.xpos[obj_id] - obj_at_close)) if obj_at_close is not None \
        else float("nan")
    return sim_s, fingers, bool(np.all(np.isfinite(d.qpos))), cs, moved


class Closing:
    """graspmap's closing (SPEC §3 step 6, src/sim/close.rs) on the replica: each joint of the
    preshape's closing synergy turns from its hold servo into a velocity drive (the command's
    velocity and stall torque, or the URDF limit's; the hand's close damping) until it reaches
    its target (then held there) or stalls (less than 0.15 rad/s of progress over 0.05 s, after
    0.1 s; it then keeps pressing). A stalled clutch leader is pinned where it is, its motor
    off, and its follower, released from the URDF mimic, closes on alone to its limit (the
    Barrett TorqueSwitch). Done when every drive is. The model's actuator and joint-range
    arrays it changes are put back by `restore`."""

    def __init__(self, m, d, hand, close_cmds, clutch=True):
        import mujoco
        self.m, self.d, self.hand, self.clutch = m, d, hand, clutch
        self.jid = lambda j: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        self.aid = lambda j: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j)
        self.eq = {m.eq_obj1id[i]: i for i in range(m.neq) if m.eq_type[i] == mujoco.mjtEq.mjEQ_JOINT}
        self.saved = [(arr, arr.copy()) for arr in (m.actuator_gainprm, m.actuator_biasprm,
                                                    m.actuator_forcerange, m.jnt_range)]
        self.broken, self.drives = set(), []
        for c in close_cmds:
            j, lim = c["joint"], hand.limits[c["joint"]]
            q = d.qpos[m.jnt_qposadr[self.jid(j)]]
            sign = 1.0 if c["target"] >= q else -1.0
            tq = c.get("stall_torque_nm", lim["effort"])
            a = self.aid(j)
            kv = hand.gain(j, "close_damping")
            m.actuator_gainprm[a, 0] = kv
            m.actuator_biasprm[a, :3] = [0.0, 0.0, -kv]
            m.actuator_forcerange[a] = [-tq, tq]
            d.ctrl[a] = sign * c.get("velocity", lim["velocity"])
            self.add(j, a, c["target"], sign, tq)

    def add(self, joint, actuator, target, sign, torque):
        self.drives.append({"joint": joint, "a": actuator, "target": target, "sign": sign,
                            "torque": torque, "q": self.m.jnt_qposadr[self.jid(joint)],
                            "done": False, "t0": self.d.time, "anchor": None})

    def restore(self):
        for arr, saved in self.saved:
            arr[:] = saved

    def step_done(self):
        d, m, hand = self.d, self.m, self.hand
        stalled = []
        for dr in self.drives:
            if dr["done"]:
                continue
            q = d.qpos[dr["q"]]
            if (dr["target"] - q) * dr["sign"] < 2e-3:
                # Reached: held at the target, as graspmap holds it.
                dr["done"] = True
                a, j = dr["a"], dr["joint"]
                kp = max(hand.gain(j, "hold_stiffness"), 10.0 * dr["torque"])
                kv = hand.gain(j, "close_damping")
                m.actuator_gainprm[a, 0] = kp
                m.actuator_biasprm[a, :3] = [0.0, -kp, -kv]
                d.ctrl[a] = dr["target"]
                continue
            if dr["anchor"] is None or abs(q - dr["anchor"][1]) > 0.15 * 0.05 or d.time - dr["t0"] < 0.1:
                dr["anchor"] = (d.time, q)
            if d.time - dr["anchor"][0] >= 0.05:
                dr["done"] = True
                stalled.append(dr)
        for dr in stalled:
            for c in hand.clutches if self.clutch else []:
                if c["leader"] != dr["joint"] or c["leader"] in self.broken:
                    continue
                self.broken.add(c["leader"])
                q = d.qpos[dr["q"]]
                m.jnt_range[self.jid(c["leader"])] = [q, q]
                m.actuator_forcerange[dr["a"]] = 0.0
                jf = self.jid(c["follower"])
                d.eq_active[self.eq[jf]] = 0
                af = self.aid(c["follower"])
                m.actuator_forcerange[af] = [-c["follower_torque_nm"], c["follower_torque_nm"]]
                d.ctrl[af] = c["follower_velocity_rad_s"]
                self.add(c["follower"], af, hand.limits[c["follower"]]["upper"], 1.0,
                         c["follower_torque_nm"])
        return all(dr["done"] for dr in self.drives)


def mujoco_traced_trial(m, hand, trial, close_cmds, clutch=True):
    """The same trial under graspmap's own wrist motion: the hand base replays the wrist pose
    graspmap recorded (`run --json` trace, interpolated), so approach, replans and the arm's
    compliance are graspmap's and only the fingers and the object are MuJoCo's; the fingers
    start closing when graspmap's did and close as graspmap's do (`Closing`)."""
    import mujoco
    tr = trial["trace"]
    ts = np.array([k["joints"]["t"] for k in tr])
    ps = np.array([k["wrist"] for k in tr])
    qs = np.array([quat_wxyz(k["wrist_xyzw"]) for k in tr])

    def wrist(t):
        i = int(np.clip(np.searchsorted(ts, t) - 1, 0, len(ts) - 2))
        u = float(np.clip((t - ts[i]) / (ts[i + 1] - ts[i]), 0.0, 1.0))
        q = qs[i] + (qs[i + 1] - qs[i]) * u
        return ps[i] + (ps[i + 1] - ps[i]) * u, q / np.linalg.norm(q)

    d, obj_id = start_hand(m, hand, trial, *wrist(0.0))
    free = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "carrier_joint")]
    fdof = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "carrier_joint")]
    t_close = {w["kind"]: w for w in trial["execution"]["waypoints"]}["close"]["t"]
    dt, t, obj_at_close, closing = m.opt.timestep, 0.0, None, None
    while t < t_close + CLOSE_TIMEOUT_S:
        # The hand base replays graspmap's wrist exactly (pose and velocity set every step,
        # the mocap weld kept on it): graspmap's trace already holds the arm's compliance, and
        # MuJoCo's default weld lags 10 mm at 0.15 m/s.
        (pa, qa), (pb, qb) = wrist(t), wrist(t + dt)
        d.mocap_pos[0], d.mocap_quat[0] = pa, qa
        d.qpos[free:free + 3], d.qpos[free + 3:free + 7] = pa, qa
        dq = np.zeros(4)
        mujoco.mju_mulQuat(dq, qb, conj(qa))
        w_world = np.zeros(3)
        mujoco.mju_quat2Vel(w_world, dq, dt)
        d.qvel[fdof:fdof + 3] = (pb - pa) / dt
        d.qvel[fdof + 3:fdof + 6] = rotate(conj(qa), w_world)  # a free joint's is local
        if closing is None and t >= t_close:
            closing, obj_at_close = Closing(m, d, hand, close_cmds, clutch), d.xpos[obj_id].copy()
        mujoco.mj_step(m, d)
        t += dt
        if closing is not None and closing.step_done():
            break
    return finish(m, d, hand, closing, t, obj_id, obj_at_close)


def contact_set(m, d, hand):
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
        finger = hand.finger(name)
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


def write_json(path, obj):
    with open(path, "w") as f:
        json.dump(obj, f)


def graspmap_sweep(exe, dt):
    spec = {"version": 1, "name": "mujoco_compare", "hands": ["barrett"],
            "scenes": ["large_diameter"], "include_no_error": True, "rho_m": [0.05],
            "directions": 6, "hold_test": False, "params": {"dt": dt}}
    with tempfile.TemporaryDirectory() as d:
        sp = os.path.join(d, "spec.json")
        write_json(sp, spec)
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
        write_json(a, cs)
        write_json(b, human_cs)
        out = subprocess.run([exe, "vf", a, "--against", b, "--json"], cwd=REPO,
                             capture_output=True, text=True)
    if out.returncode != 0:  # an empty contact set: nothing to score
        return None
    c = json.loads(out.stdout)["comparison"]
    return c["robot_vfs"], c["human_vfs"], c["position_error_mm"], c["orientation_error_deg"]


def graspmap_converge(exe, hand, scenes):
    """graspmap's convergence study of the same trials (no hold test, as here)."""
    spec = {"version": 1, "name": "mujoco_converge", "hands": [hand], "scenes": scenes,
            "include_no_error": True, "rho_m": [0.05], "directions": 6, "hold_test": False}
    with tempfile.TemporaryDirectory() as d:
        sp, js = os.path.join(d, "spec.json"), os.path.join(d, "study.json")
        write_json(sp, spec)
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
    graspmap's convergence study (docs/convergence.md) on every trial of the hand in the
    default sweep but the hold test: the same fingers on the object and VF counts at every
    timestep, VF errors within 3 mm / 5 degrees. Prints MuJoCo's rows and graspmap's for the
    same trials."""
    import mujoco
    dts = " · ".join(f"{dt * 1e3:g}" for dt in a.converge_dt)
    print(f"MuJoCo {mujoco.__version__} at {dts} ms; graspmap at its defaults, dt/2, dt/4 and "
          f"2x iterations; {a.hand}, no hold test")
    print("| trial | MuJoCo: fingers on the object, robot / human VFs | MuJoCo: VF error mm / ° "
          "at each dt | MuJoCo: spread mm / ° | MuJoCo: object moved while closing, mm | MuJoCo "
          "converged | graspmap: class | graspmap: spread mm / ° | graspmap converged |")
    print("|---|---|---|---|---|---|---|---|---|")
    hand = Hand(a.hand)
    g_rows = graspmap_converge(a.graspmap, a.hand, a.scenes)
    n_m = n_g = n_both = n = 0
    grasped = []
    for scene in a.scenes:
        models = [build_model(dt, scene, weld_timeconst=0.004, grasp_options=a.elliptic,
                              hand=hand, hand_friction=a.hand_friction) for dt in a.converge_dt]
        human = json.loads(subprocess.run(
            [a.graspmap, "run", "--scene", f"scenes/{scene}.json", "--hand", "human", "--json"],
            cwd=REPO, check=True, capture_output=True, text=True).stdout)["contact_set"]
        for b in BETAS:
            t = graspmap_trial(a.graspmap, scene, b, a.hand)
            cmds = hand.preshapes[t["execution"]["preshape"]]["close"]
            runs = []
            for m in models:
                replica = mujoco_traced_trial if a.traced else mujoco_trial
                _, fingers, finite, cs, moved = replica(m, hand, t, cmds, not a.coupled)
                v = vf_score(a.graspmap, cs, human) if finite and cs["fingers"] else None
                runs.append((fingers if finite else "NON-FINITE", v, moved))
            cls = [f"{f} {v[0]}/{v[1]}" if v else f for f, v, _ in runs]
            conv, ps, os_ = verdict(runs)
            same = len(set(cls)) == 1
            cond = "none" if b is None else f"rho50mm_beta{b}deg"
            g_cls, g_ps, g_os, g_conv = g_rows[f"{a.hand}/{scene}/{cond}/r0"]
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
    ap.add_argument("--hand-friction", type=float, default=0.8,
                    help="with --converge: friction of the hand's geoms (default graspmap's "
                         "hand_friction 0.8; MuJoCo's own default is 1)")
    ap.add_argument("--hand", default="barrett",
                    help="with --converge: the hand folder under hands/ (barrett, karlsruhe, ...)")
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
    # The timing comparison: Barrett Large Diameter, straight to where graspmap closed.
    hand = Hand("barrett")
    plans = []
    for b in BETAS:
        t = graspmap_trial(a.graspmap, "large_diameter", b)
        wp = {w["kind"]: w for w in t["execution"]["waypoints"]}
        t["execution"]["waypoints"] = [wp["start"], wp.get("close", wp["start"])]
        plans.append(t)
    cmds = hand.preshapes["wrap"]["close"]
    res = {}
    for _ in range(a.rounds):
        for dt in a.dt:
            m = build_model(dt, hand=hand)
            t0 = time.perf_counter()
            out = [mujoco_trial(m, hand, t, cmds) for t in plans]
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

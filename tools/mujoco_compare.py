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
table measured on the 2-core machine.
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


def graspmap_plan(exe, beta):
    """Start pose and closing point of graspmap's own trial for one condition."""
    args = [exe, "run", "--scene", "scenes/large_diameter.json", "--hand", "barrett",
            "--no-hold", "--json"]
    if beta is not None:
        args += ["--object-error", f"5cm@{beta}deg"]
    t = json.loads(subprocess.run(args, cwd=REPO, check=True, capture_output=True,
                                  text=True).stdout)
    wp = {w["kind"]: w for w in t["execution"]["waypoints"]}
    return wp["start"], wp.get("close", wp["start"])


def quat_wxyz(xyzw):
    x, y, z, w = xyzw
    return np.array([w, x, y, z])


def rotate(q, v):
    w, x, y, z = q
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def build_model(dt):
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
    # The arm carries the hand's weight (graspmap's arm holds it with a 5000 N/m coupling).
    for b in spec.bodies:
        b.gravcomp = 1.0
    spec.option.gravity = [0, 0, -9.81]
    wb = spec.worldbody
    table = wb.add_geom()
    table.type = mujoco.mjtGeom.mjGEOM_BOX
    table.size = [0.5, 0.5, 0.02]
    table.pos = [0, 0, -0.02]
    can = wb.add_body()
    can.name = "can"
    can.pos = [0, 0, 0.0575]
    can.add_freejoint()
    g = can.add_geom()
    g.type = mujoco.mjtGeom.mjGEOM_CYLINDER
    g.size = [0.033, 0.0575, 0]
    g.mass = 0.30
    g.friction = [0.8, 0.005, 0.0001]
    target = wb.add_body()
    target.name = "target"
    target.mocap = True
    weld = spec.add_equality()
    weld.type = mujoco.mjtEq.mjEQ_WELD
    weld.name1 = "base"
    weld.name2 = "target"
    weld.objtype = mujoco.mjtObj.mjOBJ_BODY
    for j in ["f1_j2", "f2_j2", "f3_j2"]:
        a = spec.add_actuator()
        a.name = j
        a.target = j
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_velocity(kv=2.0)
        a.forcelimited = True
        a.forcerange = [-1.5, 1.5]
    a = spec.add_actuator()
    a.name = "spread"
    a.target = "f1_j1"
    a.trntype = mujoco.mjtTrn.mjTRN_JOINT
    a.set_to_position(kp=20.0, kv=0.5)
    return spec.compile()


def mujoco_trial(m, start, close):
    import mujoco
    d = mujoco.MjData(m)
    q = quat_wxyz(start["orientation_xyzw"])
    off = rotate(q, np.array([0, 0, -BASE_T_PALM_Z]))
    p0 = np.array(start["position"]) + off
    p1 = np.array(close["position"]) + off
    free = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "carrier_joint")]
    d.qpos[free:free + 3] = p0
    d.qpos[free + 3:free + 7] = q
    d.mocap_pos[0] = p0
    d.mocap_quat[0] = q
    mujoco.mj_forward(m, d)
    dt = m.opt.timestep
    steps = 0
    # Approach at 0.15 m/s.
    dist = np.linalg.norm(p1 - p0)
    n = max(1, int(np.ceil(dist / (0.15 * dt))))
    for k in range(1, n + 1):
        d.mocap_pos[0] = p0 + (p1 - p0) * (k / n)
        mujoco.mj_step(m, d)
        steps += 1
    # Close until stall or 3 s.
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j) for j in ["f1_j2", "f2_j2", "f3_j2"]]
    dofs = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)]
            for j in ["f1_j2", "f2_j2", "f3_j2"]]
    d.ctrl[ids] = 1.5
    still, t = 0.0, 0.0
    while t < 3.0:
        mujoco.mj_step(m, d)
        steps += 1
        t += dt
        still = still + dt if np.all(np.abs(d.qvel[dofs]) < 0.15) and t > 0.1 else 0.0
        if still >= 0.05:
            break
    # Which real fingers touch the can at the end (fixed links are fused into their parents:
    # f1_* / f2_* / f3_* are the fingers, anything else of the hand is the palm).
    fingers = set()
    for i in range(d.ncon):
        c = d.contact[i]
        names = [m.body(m.geom_bodyid[g]).name for g in (c.geom1, c.geom2)]
        if "can" in names and "world" not in names:
            other = names[1] if names[0] == "can" else names[0]
            fingers.add(other[:2] if other[:2] in ("f1", "f2", "f3") else "palm")
    return steps * dt, "+".join(sorted(fingers)) or "-", bool(np.all(np.isfinite(d.qpos)))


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


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--graspmap", default=os.path.join(REPO, "target/release/graspmap"))
    ap.add_argument("--dt", type=float, nargs="*", default=[1 / 240, 1 / 500, 1 / 1000])
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds (median taken)")
    ap.add_argument("--graspmap-dt", type=float, nargs="*", default=[1 / 480, 1 / 240],
                    help="graspmap timesteps (its default is 1/480 s)")
    a = ap.parse_args()
    try:
        import mujoco
    except ImportError:
        sys.exit("this script needs MuJoCo: python3 -m pip install mujoco")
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

#!/usr/bin/env python3
"""Cross-check graspmap's grasp-quality scores (Ferrari-Canny epsilon, GWS volume) against
scipy's Qhull on real trials.

For each (hand, scene, object error) it runs `graspmap run --out`, rebuilds the grasp wrench
space from the trial's contact set (object frame, end of closing) with the conventions of
`src/quality.rs` (unit normal force, 8-edge cones, torques about the centre of mass over the
object's largest radius, mu = mean of hand and object friction), and compares Qhull's
volume and smallest facet offset with the "grasp quality" line graspmap printed.

Optional dependency of this script only: `pip install numpy scipy`. Usage, from the repo:
    cargo build --release && python3 tools/check_quality.py
Exits 1 if any trial differs by more than 1e-3 in epsilon or in volume (relative above 1).
"""
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

import numpy as np
from scipy.spatial import ConvexHull, QhullError

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXE = os.path.join(ROOT, "target", "release", "graspmap")
HAND_FRICTION = 0.8  # SimParams::hand_friction default


def object_params(scene):
    sc = json.load(open(os.path.join(ROOT, "scenes", scene + ".json")))
    urdf = os.path.normpath(os.path.join(ROOT, "scenes", sc["object"]["urdf"]))
    link = ET.parse(urdf).getroot().find("link")
    com = np.array([float(x) for x in link.find("inertial/origin").get("xyz").split()])
    friction = json.load(open(urdf.replace(".urdf", ".json"))).get("friction", 0.8)
    rho = 0.0
    for c in link.findall("collision"):
        d = np.array([float(x) for x in c.find("origin").get("xyz").split()]) - com
        g = c.find("geometry")[0]
        if g.tag == "cylinder":
            r, length = float(g.get("radius")), float(g.get("length"))
            rho = max(rho, math.hypot(abs(d[2]) + length / 2, math.hypot(d[0], d[1]) + r))
        elif g.tag == "sphere":
            rho = max(rho, np.linalg.norm(d) + float(g.get("radius")))
        elif g.tag == "box":
            half = np.array([float(x) for x in g.get("size").split()]) / 2
            rho = max(rho, np.linalg.norm(np.abs(d) + half))
    return com, rho, friction


def qhull_quality(contact_set, com, rho, mu, edges=8):
    w = []
    for f in contact_set["fingers"]:
        for c in f["contacts"]:
            n = np.array(c["normal"], dtype=float)
            n /= np.linalg.norm(n)
            a = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
            t1 = np.cross(n, a)
            t1 /= np.linalg.norm(t1)
            t2 = np.cross(n, t1)
            r = np.array(c["position"]) - com
            for j in range(edges):
                th = 2 * math.pi * j / edges
                force = n + mu * (math.cos(th) * t1 + math.sin(th) * t2)
                w.append(np.concatenate([force, np.cross(r, force) / rho]))
    if len(w) < 7:
        return 0.0, 0.0
    try:
        h = ConvexHull(np.array(w))
    except QhullError:
        try:  # near-degenerate: joggle, as graspmap does
            h = ConvexHull(np.array(w), qhull_options="QJ")
        except QhullError:  # fewer than 6 dimensions spanned
            return 0.0, 0.0
    return max((-h.equations[:, -1]).min(), 0.0), h.volume


def main():
    with tempfile.TemporaryDirectory(prefix="graspmap_check_quality_") as tmp:
        return check(tmp)


def check(out_dir):
    worst_e = worst_v = 0.0
    n = 0
    for hand in ["barrett", "karlsruhe", "franka"]:
        for scene in ["large_diameter", "small_diameter", "abducted_thumb", "pinch", "power_sphere", "precision_disc"]:
            for err in ["0", "5cm@0deg", "5cm@120deg"]:
                res = subprocess.run(
                    [EXE, "run", "--scene", f"scenes/{scene}.json", "--hand", hand,
                     "--object-error", err, "--out", out_dir],
                    cwd=ROOT, capture_output=True, text=True)
                m = re.search(r"epsilon ([0-9.]+).*GWS volume ([0-9.e+-]+)", res.stdout)
                if not m:
                    print(f"{hand} {scene} {err}: no quality line\n{res.stderr}")
                    return 1
                e, v = float(m.group(1)), float(m.group(2))
                t = json.load(open(os.path.join(out_dir, "trial.json")))
                com, rho, mu_o = object_params(scene)
                qe, qv = qhull_quality(t["contact_set"], com, rho, (HAND_FRICTION + mu_o) / 2)
                de = abs(e - qe)
                dv = abs(v - qv) / max(qv, 1.0)
                worst_e, worst_v = max(worst_e, de), max(worst_v, dv)
                n += 1
                print(f"{hand:10s} {scene:15s} {err:11s} graspmap eps {e:.4f} vol {v:.4e} | qhull eps {qe:.4f} vol {qv:.4e}")
    print(f"{n} trials: max |d eps| {worst_e:.2e}, max |d volume| {worst_v:.2e}")
    return 0 if worst_e < 1e-3 and worst_v < 1e-3 else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Writes hands/{barrett,karlsruhe,human}/<name>.urdf from the documented dimensions.

The URDFs are the models; this script only keeps them consistent (inertia tensors computed
from the collision primitives at the documented masses, every number in one place with its
source). Standard URDF only: box, cylinder, sphere, <mimic>. Run: python3 tools/gen_hands.py
Sources: docs/hand-sources.md (sections cited inline as [hands.md §x]).
"""
import math, os

PI = math.pi
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "hands")


def f(x):
    s = f"{x:.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def v3(a):
    return " ".join(f(x) for x in a)


class Shape:
    def __init__(self, kind, dims, xyz=(0, 0, 0), rpy=(0, 0, 0)):
        self.kind, self.dims, self.xyz, self.rpy = kind, dims, xyz, rpy

    def volume(self):
        if self.kind == "box":
            return self.dims[0] * self.dims[1] * self.dims[2]
        if self.kind == "cylinder":
            r, l = self.dims
            return PI * r * r * l
        return 4 / 3 * PI * self.dims[0] ** 3

    def local_inertia(self, m):
        # principal inertia about own centre, own axes (cylinder along its z)
        if self.kind == "box":
            x, y, z = self.dims
            return [m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12]
        if self.kind == "cylinder":
            r, l = self.dims
            a = m * (3 * r * r + l * l) / 12
            return [a, a, m * r * r / 2]
        r = self.dims[0]
        a = 2 / 5 * m * r * r
        return [a, a, a]

    def xml(self):
        if self.kind == "box":
            g = f'<box size="{v3(self.dims)}"/>'
        elif self.kind == "cylinder":
            g = f'<cylinder radius="{f(self.dims[0])}" length="{f(self.dims[1])}"/>'
        else:
            g = f'<sphere radius="{f(self.dims[0])}"/>'
        return f'<origin xyz="{v3(self.xyz)}" rpy="{v3(self.rpy)}"/><geometry>{g}</geometry>'


def rot_rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def inertial(mass, shapes):
    """COM and inertia (about COM, link axes) of `mass` spread by volume over `shapes`."""
    vol = sum(s.volume() for s in shapes)
    com = [sum(s.volume() * s.xyz[i] for s in shapes) / vol for i in range(3)]
    I = [[0.0] * 3 for _ in range(3)]
    for s in shapes:
        m = mass * s.volume() / vol
        R = rot_rpy(*s.rpy)
        d = s.local_inertia(m)
        for i in range(3):
            for j in range(3):
                I[i][j] += sum(R[i][k] * d[k] * R[j][k] for k in range(3))
        r = [s.xyz[i] - com[i] for i in range(3)]
        rr = sum(x * x for x in r)
        for i in range(3):
            for j in range(3):
                I[i][j] += m * ((rr if i == j else 0) - r[i] * r[j])
    return com, I


class Urdf:
    def __init__(self, name, comment, generator="tools/gen_hands.py"):
        self.name, self.comment, self.parts, self.generator = name, comment, [], generator

    def link(self, name, mass=None, shapes=(), comment=None):
        out = []
        if comment:
            out.append(f"  <!-- {comment} -->")
        out.append(f'  <link name="{name}">')
        if mass:
            com, I = inertial(mass, shapes)
            out.append(f'    <inertial><origin xyz="{v3(com)}" rpy="0 0 0"/><mass value="{f(mass)}"/>'
                       f'<inertia ixx="{I[0][0]:.4e}" ixy="{I[0][1]:.4e}" ixz="{I[0][2]:.4e}" '
                       f'iyy="{I[1][1]:.4e}" iyz="{I[1][2]:.4e}" izz="{I[2][2]:.4e}"/></inertial>')
        for s in shapes:
            out.append(f"    <visual>{s.xml()}</visual>")
            out.append(f"    <collision>{s.xml()}</collision>")
        out.append("  </link>")
        self.parts.append("\n".join(out))

    def joint(self, name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=(1, 0, 0),
              lower=0.0, upper=0.0, effort=0.0, velocity=0.0, mimic=None, comment=None):
        out = []
        if comment:
            out.append(f"  <!-- {comment} -->")
        out.append(f'  <joint name="{name}" type="{kind}">')
        out.append(f'    <parent link="{parent}"/><child link="{child}"/>')
        out.append(f'    <origin xyz="{v3(xyz)}" rpy="{v3(rpy)}"/>')
        if kind != "fixed":
            out.append(f'    <axis xyz="{v3(axis)}"/>')
            out.append(f'    <limit lower="{f(lower)}" upper="{f(upper)}" effort="{f(effort)}" velocity="{f(velocity)}"/>')
        if mimic:
            out.append(f'    <mimic joint="{mimic[0]}" multiplier="{mimic[1]:.6g}" offset="{f(mimic[2] if len(mimic) > 2 else 0)}"/>')
        out.append("  </joint>")
        self.parts.append("\n".join(out))

    def write(self, path):
        with open(path, "w") as fh:
            fh.write('<?xml version="1.0"?>\n')
            fh.write(f"<!-- Generated by {self.generator}; edit the script, not this file.\n{self.comment}\n-->\n")
            fh.write(f'<robot name="{self.name}">\n')
            fh.write("\n".join(self.parts))
            fh.write("\n</robot>\n")


def box(x, y, z, xyz=(0, 0, 0), rpy=(0, 0, 0)):
    return Shape("box", (x, y, z), xyz, rpy)


def cyl(r, l, xyz=(0, 0, 0), rpy=(0, 0, 0)):
    return Shape("cylinder", (r, l), xyz, rpy)


def sph(r, xyz=(0, 0, 0)):
    return Shape("sphere", (r,), xyz)


def capsule_like(r, length, tip=True):
    """A capsule from standard primitives: cylinder along z plus end spheres."""
    s = [cyl(r, length, (0, 0, length / 2)), sph(r, (0, 0, 0))]
    if tip:
        s.append(sph(r, (0, 0, length)))
    return s


# --------------------------------------------------------------------------------------------
def barrett():
    u = Urdf("barrett_bh8_280", """Barrett BH8-280, base frame: origin at the wrist flange centre, +z palm normal, +x along the
finger flexion axes (F3 at +y, F1/F2 at -y at spread 0). Dimensions [hands.md §1.1, §1.4-1.6]:
spread axes at x = -/+25 mm; knuckle (spread -> flexion axis) 50 mm; flexion-axis plane Dw = 76 mm;
proximal 70 mm; distal reaches 57 mm past its axis with a fixed 42 deg inward bend (in the joint
origin, so q = 0 is the bent rest); proximal 0-140 deg, q = 0 = fingers straight out in the palm
plane (the D-H zero: x2 = x1, fully open), 90 deg = perpendicular to the palm; distal 0-48 deg relative, = proximal/3 by
<mimic> (TorqueSwitch clutch released by the harness on breakaway, see hand.json); spread 0-180 deg,
F2 mirrors F1. Masses [hands.md §1.5 suggestion]: palm 0.60, knuckle 0.05, proximal 0.10,
distal 0.07 kg per finger -> 1.21 kg. Palm pad 76 x 41.5 mm (24 cells), fingertip pads 8 x 3 cells.""")
    palm_top = 0.0785
    u.link("base", 0.60, [cyl(0.045, 0.066, (0, 0, 0.033)), box(0.076, 0.046, 0.0125, (0, 0, 0.07225))],
           comment="palm body: round housing (90 mm) + top plate 76 x 46 mm")
    u.link("palm_pad", None, [box(0.076, 0.0415, 0.002, (0, 0, -0.001))],
           comment="palm tactile pad: 76 x 41.5 mm, top surface = palm frame origin")
    u.joint("palm_pad_joint", "fixed", "base", "palm_pad", (0, 0, palm_top + 0.002))
    u.link("palm")
    u.joint("palm_joint", "fixed", "palm_pad", "palm", comment="SPEC palm frame: centre of the pad surface")
    dw = 0.076
    def finger(p, parent, xyz, rpy):
        u.link(f"{p}_prox", 0.10, [box(0.024, 0.022, 0.070, (0, 0, 0.035))])
        u.joint(f"{p}_j2", "revolute", parent, f"{p}_prox", xyz, (-PI / 2, 0, 0), (1, 0, 0), 0, math.radians(140), 1.5, 1.5,
                comment=f"{p} proximal flexion: q = 0 lies flat, pointing radially out in the palm plane (D-H: x2 = x1 at theta2 = 0); + rotates it up over the palm")
        u.link(f"{p}_dist", 0.07, [box(0.020, 0.016, 0.048, (0, 0, 0.024)),
                                   cyl(0.009, 0.020, (0, 0, 0.048), (0, PI / 2, 0))])
        u.joint(f"{p}_j3", "revolute", f"{p}_prox", f"{p}_dist", (0, 0, 0.070), (math.radians(42), 0, 0), (1, 0, 0),
                0, math.radians(48), 1.0, 1.5, mimic=(f"{p}_j2", 1 / 3),
                comment=f"{p} distal: 42 deg fixed bend in the origin, coupled 1/3 (TorqueSwitch)")
        u.link(f"{p}_tip_pad", None, [box(0.016, 0.034, 0.002, (0, 0, -0.001))])
        u.joint(f"{p}_tip_pad_joint", "fixed", f"{p}_dist", f"{p}_tip_pad", (0, -0.0095, 0.039), (PI / 2, 0, 0),
                comment="fingertip pad on the inner face; pad +z = inward normal, +y along the link")
    for p, sx, ax in (("f1", -0.025, (0, 0, -1)), ("f2", 0.025, (0, 0, 1))):
        u.link(f"{p}_knuckle", 0.05, [box(0.024, 0.056, 0.012, (0, 0.025, -0.007))])
        u.joint(f"{p}_j1", "revolute", "base", f"{p}_knuckle", (sx, 0, dw), (0, 0, PI), ax, 0, PI, 5.0, 1.0,
                mimic=None if p == "f1" else ("f1_j1", 1.0),
                comment=f"{p} spread about the palm normal; frame yawed 180 deg so the finger chain matches F3's")
        finger(p, f"{p}_knuckle", (0, 0.050, 0), (0, 0, 0))
    finger("f3", "base", (0, 0.050, dw), (0, 0, 0))
    u.write(os.path.join(ROOT, "barrett", "barrett.urdf"))


# --------------------------------------------------------------------------------------------
def finger_chain(u, p, parent, base_xyz, segs, radius, flex_axis, joints, mass_per_m, abd=None):
    """segs: [(link, length)]; joints: [(name, lower, upper, effort, mimic)] one per segment."""
    prev = parent
    xyz = base_xyz
    if abd:
        name, lo, hi, eff, mim = abd
        u.link(f"{p}_abd_link", 0.005, [sph(radius * 0.9)])
        u.joint(name, "revolute", parent, f"{p}_abd_link", xyz, (0, 0, 0), (0, 1, 0), lo, hi, eff, 1.5, mim,
                comment=f"{p} MCP abduction about the palm normal")
        prev, xyz = f"{p}_abd_link", (0, 0, 0)
    for i, ((link, length), (jn, lo, hi, eff, mim)) in enumerate(zip(segs, joints)):
        u.link(link, max(0.004, mass_per_m * length), capsule_like(radius * (1 - 0.06 * i), length))
        u.joint(jn, "revolute", prev, link, xyz, (0, 0, 0), flex_axis, lo, hi, eff, 1.5, mim)
        prev, xyz = link, (0, 0, length)


# Karlsruhe choices that make it wrap (issue «Physically faithful grasps»): the index/middle MCP
# flexes to 90 deg as the ARMAR-III fingers' J0 does (the SVH stops at 45.8 deg, which with a
# 15 mm thick palm leaves a 66 mm can untouched by the proximal phalanges). The thumb keeps the
# surrogate's placement: its base at (-30, 8, 30) mm, leaning 34 deg (THUMB_LEAN) beyond the index,
# opposition up to the SVH's 0.9879 rad. The SVH's own thumb (opposition joint in front of the
# palm at the wrist, a thenar 20 mm proud of the palm face) was measured and not adopted
# (hands/karlsruhe/README.md, "The SVH's own thumb").
MCP_MAX = 1.5708
THUMB_LEAN = -0.60
OPP_MAX = 0.9879


def karlsruhe():
    u = Urdf("karlsruhe_hand", """Karlsruhe hand (5 fingers, 8 actuated DOF), a surrogate built on the Schunk SVH numbers
[hands.md §2.2] (the SVH descends from the FZI/KIT Karlsruhe hand; the fluidic original has no
public model). Base frame: origin at the wrist, +z towards the fingertips, +y palm normal, +x from
index towards little finger. Actuated: thumb_opposition, thumb_flexion, index_proximal,
index_distal, middle_proximal, middle_distal, ring, pinky (the SVH's 9 channels minus
Finger_Spread, fixed at 0 so the four fingers stay parallel). Coupled by <mimic> with the SVH
multipliers: thumb j3 x1.01511, j4 x1.44889; index DIP x1.0450; middle DIP x1.0454; ring PIP
x1.3588, DIP x1.42093; pinky PIP x1.3588, DIP x1.42307. Lengths (mm) MCP->PIP, PIP->DIP: index
48.04/26.0, middle 50.04/32.0, ring 50.04/32.0, pinky 44.54/22.0; thumb 45.96 (opposition ->
flexion), 48.5, 30.0; distal segments (mesh-only in the SVH) are our choice: 22/24/22/20, thumb 25.
Finger bases at SVH positions (index -25,0,110; middle 0,0,110; ring 22.3,0,103; pinky 43.8,0,93.5).
Simplification: the SVH palm segment e2 (ring/pinky cupping with opposition) is rigid here.
Masses: palm 0.80 kg, digits by length (about 1.3 kg in all, the SVH datasheet figure).""")
    u.link("base", 0.80, [box(0.094, 0.030, 0.100, (0.009, 0, 0.050))], comment="palm 94 x 100 x 30 mm")
    u.link("palm_pad", None, [box(0.070, 0.065, 0.002, (0, 0, -0.001))])
    u.joint("palm_pad_joint", "fixed", "base", "palm_pad", (0.009, 0.017, 0.072), (-PI / 2, 0, 0),
            comment="pad on the palm face: pad +z = palm normal (+y), pad +y towards the wrist")
    u.link("palm")
    u.joint("palm_joint", "fixed", "palm_pad", "palm")
    ax = (-1, 0, 0)  # + flexes towards the palm side (+y)
    m = 1.0  # kg per m of phalanx
    finger_chain(u, "index", "base", (-0.025, 0, 0.110), [("index_prox", 0.04804), ("index_mid", 0.026), ("index_dist", 0.022)],
                 0.0095, ax, [("index_proximal", 0, MCP_MAX, 0.6, None), ("index_distal", 0, 1.334, 0.6, None),
                              ("index_dip", 0, 1.394, 0.6, ("index_distal", 1.0450))], m)
    finger_chain(u, "middle", "base", (0, 0, 0.110), [("middle_prox", 0.05004), ("middle_mid", 0.032), ("middle_dist", 0.024)],
                 0.0095, ax, [("middle_proximal", 0, MCP_MAX, 0.6, None), ("middle_distal", 0, 1.334, 0.6, None),
                              ("middle_dip", 0, 1.334, 0.6, ("middle_distal", 1.0454))], m)
    finger_chain(u, "ring", "base", (0.0223, 0, 0.103), [("ring_prox", 0.05004), ("ring_mid", 0.032), ("ring_dist", 0.022)],
                 0.009, ax, [("ring", 0, 0.98175, 0.6, None), ("ring_pip", 0, 1.334, 0.6, ("ring", 1.3588)),
                             ("ring_dip", 0, 1.395, 0.6, ("ring", 1.42093))], m)
    finger_chain(u, "pinky", "base", (0.0438, 0, 0.0935), [("pinky_prox", 0.04454), ("pinky_mid", 0.022), ("pinky_dist", 0.020)],
                 0.0085, ax, [("pinky", 0, 0.98175, 0.6, None), ("pinky_pip", 0, 1.334, 0.6, ("pinky", 1.3588)),
                              ("pinky_dip", 0, 1.3971, 0.6, ("pinky", 1.42307))], m)
    # Thumb: opposition about its own long axis (rotates the flexion plane from across the palm
    # surface towards the palm front), then a planar flexion chain.
    u.link("thumb_base", 0.08, capsule_like(0.011, 0.04596, tip=False))
    u.joint("thumb_opposition", "revolute", "base", "thumb_base", (-0.030, 0.008, 0.030), (0, THUMB_LEAN, 0), (0, 0, 1),
            0, OPP_MAX, 1.0, 1.5, comment="thumb opposition about the thumb's own axis: 0 flexes across the palm, pi/2 straight out in front of it")
    finger_chain(u, "thumb", "thumb_base", (0, 0, 0.04596), [("thumb_prox", 0.0485), ("thumb_mid", 0.030), ("thumb_dist", 0.025)],
                 0.0105, (0, 1, 0), [("thumb_flexion", 0, 0.9704, 1.0, None), ("thumb_j3", 0, 0.98506, 1.0, ("thumb_flexion", 1.01511)),
                                     ("thumb_j4", 0, 1.406, 1.0, ("thumb_flexion", 1.44889))], 1.2)
    u.write(os.path.join(ROOT, "karlsruhe", "karlsruhe.urdf"))


def human():
    L = 0.190
    u = Urdf("human_right_hand", f"""Human right hand, 22 joints: per finger MCP abduction + MCP/PIP/DIP flexion (DIP = 2/3 PIP by
<mimic>, Lin, Wu & Huang 2000), thumb CMC flexion-adduction + palmar abduction + opposition + CMC flexion + MCP + IP. Segment lengths are
Buchholz, Armstrong & Goldstein (1992) ratios at hand length L = {L*1000:.0f} mm [hands.md §3.1]:
index 50.4/27.2/18.4, middle 52.6/32.3/20.5, ring 49.2/31.4/20.3, little 39.1/22.2/17.7, thumb
metacarpal 47.7, proximal 37.2, distal 30.0 mm. MCP positions along the hand from the metacarpal
lengths (CMC 15 mm above the wrist crease); finger spacing ~21 mm (breadth ~85 mm). Capsule-like
segments (cylinder + spheres). Base frame: origin at the wrist crease, +z towards the fingertips,
+y palm normal, +x from index to little finger. Total mass about 0.45 kg.""")
    u.link("base", 0.32, [box(0.082, 0.026, 0.086, (0, 0, 0.043))], comment="palm")
    u.link("palm_pad", None, [box(0.064, 0.060, 0.002, (0, 0, -0.001))])
    u.joint("palm_pad_joint", "fixed", "base", "palm_pad", (0, 0.015, 0.055), (-PI / 2, 0, 0))
    u.link("palm")
    u.joint("palm_joint", "fixed", "palm_pad", "palm")
    ax = (-1, 0, 0)
    r = {"thumb": (0.251, 0.196, 0.158), "index": (0.374, 0.265, 0.143, 0.097), "middle": (0.373, 0.277, 0.170, 0.108),
         "ring": (0.336, 0.259, 0.165, 0.107), "little": (0.295, 0.206, 0.117, 0.093)}
    xs = {"index": -0.031, "middle": -0.010, "ring": 0.011, "little": 0.031}
    rad = {"index": 0.0085, "middle": 0.0088, "ring": 0.0082, "little": 0.0074}
    abd = {"index": 0.35, "middle": 0.17, "ring": 0.35, "little": 0.52}
    for n in ("index", "middle", "ring", "little"):
        meta, p, mm, d = r[n]
        finger_chain(u, n, "base", (xs[n], 0, 0.015 + meta * L * 0.95), [(f"{n}_prox", p * L), (f"{n}_mid", mm * L), (f"{n}_dist", d * L)],
                     rad[n], ax, [(f"{n}_mcp", -0.17, 1.57, 0.5, None), (f"{n}_pip", 0, 1.92, 0.5, None),
                                  (f"{n}_dip", 0, 1.40, 0.5, (f"{n}_pip", 2 / 3))], 0.40,
                     abd=(f"{n}_abd", -abd[n], abd[n], 0.5, None))
    meta, p, d = r["thumb"]
    # The CMC is a saddle joint with two axes (Hollister et al. 1992): flexion-adduction in the
    # palm plane, which swings the metacarpal towards the index, and palmar abduction, which lifts
    # it in front of the palm. Both are 0 in the rest pose (metacarpal leaning 37 deg beyond the
    # index, in the palm plane); a hammer grip (Small Diameter) needs both to bring the thumb over
    # the wrapped fingers (hands/human/README.md). Small links carry the axes.
    CMC_EFFORT = 2.0  # N.m: a co-contracted thenar holds the thumb's base (hands/human/README.md)
    u.link("thumb_cmc_link", 0.005, [sph(0.005)])
    u.joint("thumb_cmc_add", "revolute", "base", "thumb_cmc_link", (-0.028, 0.006, 0.018), (0, 0, 0), (0, 1, 0), 0, 0.6, CMC_EFFORT, 1.5,
            comment="thumb CMC flexion-adduction (in the palm plane, towards the index)")
    u.link("thumb_base", 0.005, [sph(0.005)])
    u.joint("thumb_cmc_abd", "revolute", "thumb_cmc_link", "thumb_base", (0, 0, 0), (0, -0.65, 0), (-1, 0, 0), 0, 1.0, CMC_EFFORT, 1.5,
            comment="thumb CMC palmar abduction (lifts the metacarpal in front of the palm)")
    u.link("thumb_meta", 0.03, capsule_like(0.011, meta * L, tip=False))
    u.joint("thumb_cmc_opp", "revolute", "thumb_base", "thumb_meta", (0, 0, 0), (0, 0, 0), (0, 0, 1), 0, 1.6, 0.6, 1.5,
            comment="thumb CMC opposition (rotation about the metacarpal, turns the flexion plane to the palm front)")
    u.link("thumb_meta2", 0.01, [sph(0.011)])
    u.joint("thumb_cmc_flex", "revolute", "thumb_meta", "thumb_meta2", (0, 0, meta * L), (0, 0, 0), (0, 1, 0), -0.3, 0.9, 0.6, 1.5,
            comment="thumb CMC flexion at the metacarpal head (the metacarpal is a link of its own above)")
    u.link("thumb_prox", 0.02, capsule_like(0.0100, p * L))
    u.joint("thumb_mcp", "revolute", "thumb_meta2", "thumb_prox", (0, 0, 0), (0, 0, 0), (0, 1, 0), 0, 1.2, 0.6, 1.5)
    u.link("thumb_dist", 0.015, capsule_like(0.0095, d * L))
    u.joint("thumb_ip", "revolute", "thumb_prox", "thumb_dist", (0, 0, p * L), (0, 0, 0), (0, 1, 0), 0, 1.4, 0.6, 1.5)
    u.write(os.path.join(ROOT, "human", "human.urdf"))


if __name__ == "__main__":
    for d in ("barrett", "karlsruhe", "human"):
        os.makedirs(os.path.join(ROOT, d), exist_ok=True)
    barrett()
    karlsruhe()
    human()
    print("wrote hands/barrett/barrett.urdf hands/karlsruhe/karlsruhe.urdf hands/human/human.urdf")

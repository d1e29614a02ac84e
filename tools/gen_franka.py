#!/usr/bin/env python3
"""Writes hands/franka/franka.urdf and its STL collision meshes (hands/franka/meshes/*.stl).

The Franka Emika Hand: the parallel-jaw baseline every dexterous hand is compared against.
Dimensions and limits (sources in hands/franka/README.md):
  * fingers on prismatic joints 58.4 mm above the hand flange frame, each 0..40 mm
    (80 mm stroke), the second finger a <mimic> of the first [franka_description hand.urdf];
  * continuous grasping force 70 N, speed 50 mm/s per finger [Panda datasheet];
  * hand 0.73 kg, fingers 15 g each [datasheet; franka_description inertials];
  * hand body 62 x 205 x 58.4 mm with chamfered top edges; fingers 21 x 20 x 53.5 mm with a
    narrower tip, flat pads facing each other [franka_description collision meshes, measured
    as bounding boxes].
The collision shapes are binary STL meshes (convex: the harness uses each mesh's hull), so the
shipped data exercises the mesh path. Run: python3 tools/gen_franka.py (CI checks the committed
files are exactly what it writes).
"""
import itertools, math, os, struct

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "hands", "franka")


def f(x):
    s = f"{x:.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def hull_of_boxes(boxes):
    """Corner points of axis-aligned boxes ((x0,x1),(y0,y1),(z0,z1)) and the triangles of their
    convex hull (a tiny gift-wrapping over all point triples: fine for 16 points)."""
    pts = []
    for (xs, ys, zs) in boxes:
        for x, y, z in itertools.product(xs, ys, zs):
            if (x, y, z) not in pts:
                pts.append((x, y, z))
    tris = []
    n = len(pts)

    def sub(a, b):
        return (a[0] - b[0], a[1] - b[1], a[2] - b[2])

    def cross(a, b):
        return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])

    def dot(a, b):
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

    faces = {}
    for i, j, k in itertools.combinations(range(n), 3):
        nrm = cross(sub(pts[j], pts[i]), sub(pts[k], pts[i]))
        if dot(nrm, nrm) < 1e-18:
            continue
        side = [dot(nrm, sub(pts[m], pts[i])) for m in range(n)]
        if all(s <= 1e-12 for s in side):
            key = tuple(sorted(m for m in range(n) if abs(side[m]) <= 1e-12))
            faces.setdefault(key, nrm)
        elif all(s >= -1e-12 for s in side):
            key = tuple(sorted(m for m in range(n) if abs(side[m]) <= 1e-12))
            faces.setdefault(key, (-nrm[0], -nrm[1], -nrm[2]))
    for key, nrm in sorted(faces.items()):
        # Order the face's points around its centroid, counter-clockwise seen from outside.
        c = [sum(pts[m][a] for m in key) / len(key) for a in range(3)]
        u = sub(pts[key[0]], c)
        ul = math.sqrt(dot(u, u))
        u = (u[0] / ul, u[1] / ul, u[2] / ul)
        nl = math.sqrt(dot(nrm, nrm))
        nn = (nrm[0] / nl, nrm[1] / nl, nrm[2] / nl)
        v = cross(nn, u)
        ring = sorted(key, key=lambda m: math.atan2(dot(sub(pts[m], c), v), dot(sub(pts[m], c), u)))
        for a in range(1, len(ring) - 1):
            tris.append((ring[0], ring[a], ring[a + 1]))
    return pts, tris


def write_stl(path, pts, tris):
    with open(path, "wb") as fh:
        fh.write(b"graspmap tools/gen_franka.py".ljust(80, b" "))
        fh.write(struct.pack("<I", len(tris)))
        for t in tris:
            a, b, c = (pts[i] for i in t)
            u = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
            w = (c[0] - a[0], c[1] - a[1], c[2] - a[2])
            nrm = (u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0])
            l = math.sqrt(sum(x * x for x in nrm)) or 1.0
            fh.write(struct.pack("<3f", *(x / l for x in nrm)))
            for p in (a, b, c):
                fh.write(struct.pack("<3f", *p))
            fh.write(struct.pack("<H", 0))


def box_inertia(m, x, y, z):
    return (m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12)


def main():
    os.makedirs(os.path.join(ROOT, "meshes"), exist_ok=True)
    # Hand body: a 62 x 205 mm block to 45 mm, chamfered to 44 x 180 mm at its top (58.4 mm).
    hand = hull_of_boxes([((-0.031, 0.031), (-0.1025, 0.1025), (0.0, 0.045)),
                          ((-0.022, 0.022), (-0.09, 0.09), (0.045, 0.0584))])
    write_stl(os.path.join(ROOT, "meshes", "hand.stl"), *hand)
    # Finger (left; the right one is the same mesh turned 180 deg about z): pad face at y = 0,
    # 21 mm wide (x), 20 mm thick (y) to 40 mm, then a 17 x 12 mm tip to 53.5 mm.
    finger = hull_of_boxes([((-0.0105, 0.0105), (0.0, 0.02), (0.0, 0.04)),
                            ((-0.0085, 0.0085), (0.0, 0.012), (0.04, 0.0535))])
    write_stl(os.path.join(ROOT, "meshes", "finger.stl"), *finger)
    ih = box_inertia(0.70, 0.062, 0.205, 0.0584)
    fi = box_inertia(0.015, 0.021, 0.02, 0.0535)
    inert = lambda m, com, i: (f'<inertial><origin xyz="{" ".join(f(c) for c in com)}" rpy="0 0 0"/><mass value="{f(m)}"/>'
                               f'<inertia ixx="{i[0]:.4e}" ixy="0" ixz="0" iyy="{i[1]:.4e}" iyz="0" izz="{i[2]:.4e}"/></inertial>')
    urdf = f"""<?xml version="1.0"?>
<!-- Generated by tools/gen_franka.py; edit the script, not this file.
Franka Emika Hand (parallel-jaw gripper): 2 fingers, 1 actuated DOF (the second finger mimics
the first), 80 mm stroke, 70 N continuous grasping force. Sources: hands/franka/README.md. -->
<robot name="franka_hand">
  <link name="hand">
    {inert(0.70, (0, 0, 0.03), ih)}
    <visual><geometry><mesh filename="meshes/hand.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/hand.stl"/></geometry></collision>
  </link>
  <link name="palm"/>
  <joint name="palm_joint" type="fixed"><parent link="hand"/><child link="palm"/><origin xyz="0 0 0.0584" rpy="0 0 0"/></joint>
  <link name="palm_pad">
    <collision><origin xyz="0 0 -0.001" rpy="0 0 0"/><geometry><box size="0.04 0.16 0.002"/></geometry></collision>
  </link>
  <joint name="palm_pad_joint" type="fixed"><parent link="palm"/><child link="palm_pad"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>
  <link name="left_finger">
    {inert(0.015, (0, 0.01, 0.027), fi)}
    <visual><geometry><mesh filename="meshes/finger.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/finger.stl"/></geometry></collision>
  </link>
  <link name="right_finger">
    {inert(0.015, (0, 0.01, 0.027), fi)}
    <visual><geometry><mesh filename="meshes/finger.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/finger.stl"/></geometry></collision>
  </link>
  <joint name="finger_joint1" type="prismatic">
    <parent link="hand"/><child link="left_finger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="70" velocity="0.05"/>
  </joint>
  <joint name="finger_joint2" type="prismatic">
    <parent link="hand"/><child link="right_finger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 3.141593"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="70" velocity="0.05"/>
    <mimic joint="finger_joint1" multiplier="1" offset="0"/>
  </joint>
</robot>
"""
    with open(os.path.join(ROOT, "franka.urdf"), "w") as fh:
        fh.write(urdf)
    print("wrote hands/franka/franka.urdf, meshes/hand.stl, meshes/finger.stl")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Writes objects/*.urdf and their sidecar *.json (friction, description). Object frame origin
at the centre of the object's base (bottom face), +z up, so a pose z = table height sets it on
the table. Dimensions are real-object sizes (largest axis about 10 cm), noted per object."""
import json, math, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from gen_hands import Urdf, box, cyl, sph

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "objects")

def obj(name, mass, shapes, friction, desc):
    u = Urdf(name, desc, "tools/gen_objects.py")
    u.link("body", mass, shapes)
    u.write(os.path.join(OUT, f"{name}.urdf"))
    json.dump({"version": 1, "friction": friction, "restitution": 0.0, "description": desc},
              open(os.path.join(OUT, f"{name}.json"), "w"), indent=2)
    open(os.path.join(OUT, f"{name}.json"), "a").write("\n")

os.makedirs(OUT, exist_ok=True)
obj("table", 20.0, [box(1.0, 1.0, 0.04, (0, 0, -0.02))], 0.6, "Table top 1 x 1 m, 40 mm thick; top surface at the origin (z = 0). Used as a fixed body.")
obj("large_cylinder", 0.30, [cyl(0.033, 0.115, (0, 0, 0.0575))], 0.8, "Large Diameter object: a drinks can, diameter 66 mm, height 115 mm, 0.30 kg (half full).")
obj("small_cylinder", 0.08, [cyl(0.0125, 0.110, (0, 0, 0.055))], 0.8, "Small Diameter object: a handle/rod, diameter 25 mm, length 110 mm, 0.08 kg, standing upright.")
obj("medium_cylinder", 0.10, [cyl(0.0175, 0.100, (0, 0, 0.05))], 0.8, "Abducted Thumb object: a thick marker / small spray can, diameter 35 mm, height 100 mm, 0.10 kg.")
obj("small_block", 0.10, [box(0.022, 0.022, 0.060, (0, 0, 0.030))], 0.8, "Pinch object: a small block 22 x 22 x 60 mm (a glue stick or a marker cap standing up), 0.10 kg.")
obj("ball", 0.12, [sph(0.040, (0, 0, 0.040))], 0.8, "Power Sphere object: a ball, diameter 80 mm, 0.12 kg. Rests on ball_stand.")
obj("disc", 0.20, [cyl(0.045, 0.015, (0, 0, 0.0075))], 0.8, "Precision Disc object: a lid, diameter 90 mm, 15 mm thick, 0.20 kg (a ceramic lid). Rests on disc_stand so fingertips reach the rim.")
# Three 10 mm pegs on the post's rim hold the ball like a ring: it rests on them (centre
# 42.4 mm above the post top, so the scene puts the ball's base at z = 32.4 mm) without
# touching the post, and cannot roll off.
pegs = [sph(0.005, (round(0.015 * math.cos(a), 6), round(0.015 * math.sin(a), 6), 0.030))
        for a in (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)]
obj("ball_stand", 0.2, [cyl(0.020, 0.030, (0, 0, 0.015))] + pegs, 0.8, "Fixture: a post of diameter 40 mm, 30 mm tall, with three 10 mm pegs at radius 15 mm on its top that hold the ball like a ring so it cannot roll.")
obj("block_stand", 0.3, [box(0.012, 0.012, 0.070, (0, 0, 0.035))], 0.8, "Fixture: a thin pedestal 12 x 12 x 70 mm that raises the pinch block so a side pinch clears the table (at 40 mm the Karlsruhe start pose put its thumb 22.6 mm into the table).")
obj("disc_stand", 0.2, [cyl(0.025, 0.050, (0, 0, 0.025))], 0.8, "Fixture: a post of diameter 50 mm, 50 mm tall, under the disc.")
print("wrote objects/")

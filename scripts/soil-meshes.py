#!/usr/bin/env python3
"""Writes the shipped meshes of the soil scenes (ASCII STL, metres) into scenes/meshes/.

blade.stl  a flat cutting blade: a closed plate 3 mm thick, 200 mm wide (y, centred on 0)
           and 120 mm long; its cutting edge lies along the y axis at the origin, its front
           face (the face the soil sees) is the plane x = 0 and it rises along +z, so as
           written it is a vertical blade (rake angle 90°); a scene tilts it to a rake angle
           alpha with `rotation = [0, alpha - 90, 0]` [deg] and places the edge with `offset`.
bucket.stl an excavator bucket: a curved shell (floor and back as a circular arc of radius
           120 mm over 150°, 3 mm thick) between two side plates, 160 mm wide; the opening
           faces +x at t = 0 with the cutting lip at the origin.

Run `python3 scripts/soil-meshes.py` from the checkout; the output is deterministic.
"""
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "scenes", "meshes")


def write_stl(path, name, triangles):
    with open(path, "w") as f:
        f.write(f"solid {name}\n")
        for a, b, c in triangles:
            u = [b[i] - a[i] for i in range(3)]
            v = [c[i] - a[i] for i in range(3)]
            n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
            ln = math.sqrt(sum(x * x for x in n)) or 1.0
            n = [x / ln for x in n]
            f.write(f"  facet normal {n[0]:.9e} {n[1]:.9e} {n[2]:.9e}\n    outer loop\n")
            for p in (a, b, c):
                f.write(f"      vertex {p[0]:.9e} {p[1]:.9e} {p[2]:.9e}\n")
            f.write("    endloop\n  endfacet\n")
        f.write(f"endsolid {name}\n")


def quad(a, b, c, d):
    """Two triangles of the quad a-b-c-d (counter-clockwise seen from its outside)."""
    return [(a, b, c), (a, c, d)]


def box(lo, hi):
    """The 12 outward triangles of an axis-aligned box."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    p = lambda i, j, k: (x1 if i else x0, y1 if j else y0, z1 if k else z0)
    t = []
    t += quad(p(0, 0, 0), p(0, 1, 0), p(1, 1, 0), p(1, 0, 0))  # bottom (-z)
    t += quad(p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1))  # top (+z)
    t += quad(p(0, 0, 0), p(0, 0, 1), p(0, 1, 1), p(0, 1, 0))  # -x
    t += quad(p(1, 0, 0), p(1, 1, 0), p(1, 1, 1), p(1, 0, 1))  # +x
    t += quad(p(0, 0, 0), p(1, 0, 0), p(1, 0, 1), p(0, 0, 1))  # -y
    t += quad(p(0, 1, 0), p(0, 1, 1), p(1, 1, 1), p(1, 1, 0))  # +y
    return t


def blade():
    return box((-0.003, -0.1, 0.0), (0.0, 0.1, 0.12))


def bucket():
    """Shell of an arc (centre (0, 0, R) seen from the side, the lip at the origin) swept
    along y, closed by two side plates; every face is outward."""
    r_in, t, half_w, n = 0.12, 0.003, 0.08, 30
    r_out = r_in + t
    # the arc runs from the lip (angle -90°, straight below the centre: the origin) back and
    # up over 150° of the circle around the centre (0, 0, r_in)
    a0, a1 = -math.pi / 2, -math.pi / 2 - math.radians(150.0)
    cz = r_in

    def pt(r, a, y):
        return (r * math.cos(a) + (0.0 if r == r_in else 0.0), y, cz + r * math.sin(a))

    # shift so the inner lip point is at x = 0: cos(-90°) = 0 already
    tri = []
    angles = [a0 + (a1 - a0) * i / n for i in range(n + 1)]
    for i in range(n):
        a, b = angles[i], angles[i + 1]
        # inner face (normal towards the centre): seen from the centre, counter-clockwise
        tri += quad(pt(r_in, a, -half_w), pt(r_in, a, half_w), pt(r_in, b, half_w), pt(r_in, b, -half_w))
        # outer face (normal away from the centre)
        tri += quad(pt(r_out, a, -half_w), pt(r_out, b, -half_w), pt(r_out, b, half_w), pt(r_out, a, half_w))
    # the two ends of the shell (lip and top edge)
    for a in (a0, a1):
        tri += quad(pt(r_in, a, -half_w), pt(r_out, a, -half_w), pt(r_out, a, half_w), pt(r_in, a, half_w))
    # side plates: a fan over the circular segment between the arc and its chord, 3 mm thick
    for y0, y1 in ((-half_w - t, -half_w), (half_w, half_w + t)):
        chord_mid = None
        for y in (y0, y1):
            c = (0.0, y, cz)
            for i in range(n):
                a, b = angles[i], angles[i + 1]
                pa = (r_out * math.cos(a), y, cz + r_out * math.sin(a))
                pb = (r_out * math.cos(b), y, cz + r_out * math.sin(b))
                tri.append((c, pa, pb) if y == y0 else (c, pb, pa))
            # close the plate along its edge: the chord from the lip to the top edge through
            # the centre is left as the plate's straight edges (centre to both ends)
        for i in range(n):
            a, b = angles[i], angles[i + 1]
            pa0 = (r_out * math.cos(a), y0, cz + r_out * math.sin(a))
            pb0 = (r_out * math.cos(b), y0, cz + r_out * math.sin(b))
            pa1 = (r_out * math.cos(a), y1, cz + r_out * math.sin(a))
            pb1 = (r_out * math.cos(b), y1, cz + r_out * math.sin(b))
            tri += quad(pa0, pb0, pb1, pa1)
        for a in (a0, a1):
            c0, c1 = (0.0, y0, cz), (0.0, y1, cz)
            p0 = (r_out * math.cos(a), y0, cz + r_out * math.sin(a))
            p1 = (r_out * math.cos(a), y1, cz + r_out * math.sin(a))
            tri += quad(c0, p0, p1, c1)
    return tri


if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    write_stl(os.path.join(OUT, "blade.stl"), "blade", blade())
    print("wrote scenes/meshes/blade.stl")

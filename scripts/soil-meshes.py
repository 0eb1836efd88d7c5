#!/usr/bin/env python3
"""Writes the shipped mesh of the soil scenes (ASCII STL) into scenes/meshes/.

blade.stl  a flat cutting blade of unit length: a closed plate 0.05 thick and 4 wide (y,
           centred on 0) rising from its cutting edge, which lies along the y axis at the
           origin; its front face (the face the soil sees) is the plane x = 0. The edge is
           sharpened: the back is bevelled at 15 degrees to the front face over the lowest
           0.187, so the lowest face of the blade (the bevel) faces down and back at any rake
           above 15 degrees and moves away from the soil below the cut (a square 0.05 edge
           bears on the soil like a footing: 3.1-3.9 N of the 45-degree blade's draft
           against 1.9-3.8 N sharpened, tests/tests/soil.rs). As written it
           is a vertical blade (rake angle 90°) 1 long: a scene sets its length [m] with
           `scale` (a 63 mm blade: scale = 0.063, 3.2 mm thick, 252 mm wide), tilts it to a
           rake angle alpha with `orientation = [0, alpha - 90, 0]` [deg] and places the edge
           with `offset` [m].

bucket.stl         an excavator bucket, in metres, its origin at the hinge (the top of the back
                   wall, the point it curls about): a J-shaped shell of zero thickness (its
                   mid-surface) 0.16 wide (y from -0.08 to 0.08): the bottom runs back from
                   the cutting edge at (0.12, y, -0.10) to x = 0.04, turns up through a
                   quarter circle of radius 0.04 into the back wall x = 0, which rises to the
                   hinge height z = 0; two side plates close it. The mouth is the plane
                   through the cutting edge and the hinge line.
bucket_inside.stl  the closed prism the shell and the mouth enclose (the arc as 8 chords): a
                   measurement region of what the bucket holds. Its faces other than the mouth
                   lie on the shell, so a grain centre enters it only through the mouth.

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


def prism(poly, y0, y1):
    """The outward triangles of the prism of the convex polygon `poly` [(x, z), ...], listed
    clockwise in the (x, z) plane (counter-clockwise seen from -y), between y0 and y1."""
    t = []
    n = len(poly)
    for i in range(n):
        (xa, za), (xb, zb) = poly[i], poly[(i + 1) % n]
        t += quad((xa, y0, za), (xb, y0, zb), (xb, y1, zb), (xa, y1, za))
    for i in range(1, n - 1):
        a, b, c = poly[0], poly[i], poly[i + 1]
        t.append(((a[0], y0, a[1]), (c[0], y0, c[1]), (b[0], y0, b[1])))
        t.append(((a[0], y1, a[1]), (b[0], y1, b[1]), (c[0], y1, c[1])))
    return t


def blade():
    zb = 0.05 / math.tan(math.radians(15.0))
    return prism([(0.0, 0.0), (-0.05, zb), (-0.05, 1.0), (0.0, 1.0)], -2.0, 2.0)


def bucket_profile():
    """The bucket's cross-section (x, z) [m] from the cutting edge round to the hinge,
    clockwise in the (x, z) plane (as `prism` wants)."""
    pts = [(0.12, -0.10), (0.04, -0.10)]
    for k in range(1, 9):
        a = math.radians(-90.0 - 90.0 * k / 8)
        pts.append((0.04 + 0.04 * math.cos(a), -0.06 + 0.04 * math.sin(a)))
    pts.append((0.0, 0.0))
    return pts


def bucket():
    prof = bucket_profile()
    t = []
    # the shell: the profile swept across the width (open at the mouth)
    for (xa, za), (xb, zb) in zip(prof, prof[1:]):
        t += quad((xa, -0.08, za), (xb, -0.08, zb), (xb, 0.08, zb), (xa, 0.08, za))
    # the side plates: the profile closed by the mouth, fanned from the cutting edge
    a = prof[0]
    for b, c in zip(prof[1:], prof[2:]):
        t.append(((a[0], -0.08, a[1]), (c[0], -0.08, c[1]), (b[0], -0.08, b[1])))
        t.append(((a[0], 0.08, a[1]), (b[0], 0.08, b[1]), (c[0], 0.08, c[1])))
    return t


if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    write_stl(os.path.join(OUT, "blade.stl"), "blade", blade())
    write_stl(os.path.join(OUT, "bucket.stl"), "bucket", bucket())
    write_stl(os.path.join(OUT, "bucket_inside.stl"), "bucket_inside",
              prism(bucket_profile(), -0.08, 0.08))
    print("wrote scenes/meshes/blade.stl, bucket.stl, bucket_inside.stl")

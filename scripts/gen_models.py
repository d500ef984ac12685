#!/usr/bin/env python3
"""Generates the bundled workcell of the paper's Figure 1 into models/.

    python3 scripts/gen_models.py            # (re)write every file under models/
    python3 scripts/gen_models.py --check    # exit 1 when a file under models/ is out of date

Standard library only; the output is byte-for-byte the same on every run. Besides writing the
files, the script checks what it writes and stops with an error when a check fails: meshes
closed and outward, face numbering, the URDF chain against the DH table, reach of the wrist
over the V-area, B's slot and the regrasp area, no overlap between bodies or between the arm
at home and the world, and the V-area inside the range finder's field of view.
"""

import math
import os
import sys

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
MODELS = os.path.join(ROOT, "models")
PI = math.pi


class GenError(Exception):
    pass


def check(cond, message):
    if not cond:
        raise GenError(message)


# ---------------------------------------------------------------------------------------------
# Small linear algebra on tuples (3-vectors) and lists of lists (3x3 and 4x4 matrices).

def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def mul(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    return math.sqrt(dot(a, a))


def unit(a):
    n = norm(a)
    check(n > 0, "zero vector")
    return mul(a, 1.0 / n)


def mat_mul(a, b):
    n, m, k = len(a), len(b[0]), len(b)
    return [[sum(a[i][t] * b[t][j] for t in range(k)) for j in range(m)] for i in range(n)]


def mat_t(a):
    return [list(r) for r in zip(*a)]


def rot_x(t):
    c, s = math.cos(t), math.sin(t)
    return [[1, 0, 0], [0, c, -s], [0, s, c]]


def rot_y(t):
    c, s = math.cos(t), math.sin(t)
    return [[c, 0, s], [0, 1, 0], [-s, 0, c]]


def rot_z(t):
    c, s = math.cos(t), math.sin(t)
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def rot_rpy(rpy):
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return mat_mul(rot_z(rpy[2]), mat_mul(rot_y(rpy[1]), rot_x(rpy[0])))


def rpy_from_rot(r):
    pitch = math.asin(max(-1.0, min(1.0, -r[2][0])))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(r[2][1], r[2][2])
        yaw = math.atan2(r[1][0], r[0][0])
    else:
        roll = 0.0
        yaw = math.atan2(-r[0][1], r[1][1])
    return (roll, pitch, yaw)


def rot_apply(r, v):
    return tuple(r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2] for i in range(3))


class Tf:
    """Rigid transform: rotation matrix r and translation p."""

    def __init__(self, r=None, p=(0.0, 0.0, 0.0)):
        self.r = r if r is not None else [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        self.p = tuple(p)

    @staticmethod
    def xyz_rpy(xyz, rpy):
        return Tf(rot_rpy(rpy), xyz)

    def __mul__(self, o):
        return Tf(mat_mul(self.r, o.r), add(rot_apply(self.r, o.p), self.p))

    def apply(self, v):
        return add(rot_apply(self.r, v), self.p)

    def inv(self):
        rt = mat_t(self.r)
        return Tf(rt, mul(rot_apply(rt, self.p), -1.0))

    def axis(self, i):
        return (self.r[0][i], self.r[1][i], self.r[2][i])


def tz(d):
    return Tf(p=(0.0, 0.0, d))


def tx(a):
    return Tf(p=(a, 0.0, 0.0))


def rx(t):
    return Tf(rot_x(t))


def rz(t):
    return Tf(rot_z(t))


# ---------------------------------------------------------------------------------------------
# Polygon meshes: planar polygons, ear-clipped, written as triangles face after face so that
# the project's face numbering (faces in the order of their lowest-numbered triangle) is the
# order in which the polygons were added.

def ear_clip(points2d):
    """Triangulates a simple counter-clockwise polygon; returns index triples (deterministic:
    always clips the lowest-numbered ear)."""
    idx = list(range(len(points2d)))
    tris = []

    def area2(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    def inside(p, a, b, c):
        return area2(a, b, p) >= -1e-15 and area2(b, c, p) >= -1e-15 and area2(c, a, p) >= -1e-15

    guard = 0
    while len(idx) > 3:
        guard += 1
        check(guard < 10000, "ear clipping does not terminate")
        found = False
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = points2d[i0], points2d[i1], points2d[i2]
            if area2(a, b, c) <= 1e-14:
                continue
            if any(inside(points2d[j], a, b, c) for j in idx if j not in (i0, i1, i2)):
                continue
            tris.append((i0, i1, i2))
            del idx[k]
            found = True
            break
        check(found, "no ear found (polygon not simple or not counter-clockwise)")
    check(len(idx) == 3, "degenerate polygon")
    tris.append((idx[0], idx[1], idx[2]))
    return tris


def newell_normal(pts):
    n = (0.0, 0.0, 0.0)
    for i in range(len(pts)):
        a, b = pts[i], pts[(i + 1) % len(pts)]
        n = add(n, ((a[1] - b[1]) * (a[2] + b[2]), (a[2] - b[2]) * (a[0] + b[0]),
                    (a[0] - b[0]) * (a[1] + b[1])))
    return n


class Mesh:
    def __init__(self, name):
        self.name = name
        self.vertices = []
        self.vertex_index = {}
        self.triangles = []
        self.faces = []  # (label, normal, offset, [triangle indices], polygon)

    def vertex(self, p):
        key = tuple(round(c, 12) for c in p)
        if key not in self.vertex_index:
            self.vertex_index[key] = len(self.vertices)
            self.vertices.append(key)
        return self.vertex_index[key]

    def add_polygon(self, pts, outward, label):
        """A planar face; `pts` in either orientation, `outward` the outward normal."""
        n = unit(newell_normal(pts))
        o = unit(outward)
        check(abs(abs(dot(n, o)) - 1.0) < 1e-9, "%s/%s: normal %r is not %r" % (
            self.name, label, n, o))
        if dot(n, o) < 0:
            pts = list(reversed(pts))
        offset = dot(o, pts[0])
        for p in pts:
            check(abs(dot(o, p) - offset) < 1e-12, "%s/%s not planar" % (self.name, label))
        # Project on a basis (u, v) of the plane with u x v = outward: counter-clockwise in 2-D.
        helper = (1.0, 0.0, 0.0) if abs(o[0]) < 0.9 else (0.0, 1.0, 0.0)
        u = unit(cross(helper, o))
        v = cross(o, u)
        pts2 = [(dot(p, u), dot(p, v)) for p in pts]
        first = len(self.triangles)
        for (a, b, c) in ear_clip(pts2):
            self.triangles.append((self.vertex(pts[a]), self.vertex(pts[b]), self.vertex(pts[c])))
        self.faces.append((label, o, offset, list(range(first, len(self.triangles))), pts))

    def tri_points(self, t):
        return [self.vertices[i] for i in self.triangles[t]]

    def tri_normal(self, t):
        a, b, c = self.tri_points(t)
        return cross(sub(b, a), sub(c, a))

    def validate(self):
        """Closed, manifold, outward; returns (volume, centroid)."""
        directed = {}
        for t, tri in enumerate(self.triangles):
            check(norm(self.tri_normal(t)) > 1e-12, "%s: degenerate triangle %d" % (self.name, t))
            for k in range(3):
                e = (tri[k], tri[(k + 1) % 3])
                check(e not in directed, "%s: edge %r used twice in one direction" % (self.name, e))
                directed[e] = t
        for (a, b) in directed:
            check((b, a) in directed, "%s: open edge %r" % (self.name, (a, b)))
        vol = 0.0
        c = (0.0, 0.0, 0.0)
        for t in range(len(self.triangles)):
            a, b, d = self.tri_points(t)
            v6 = dot(a, cross(b, d))
            vol += v6 / 6.0
            c = add(c, mul(add(add(a, b), d), v6 / 24.0))
        check(vol > 0, "%s: inside out (volume %g)" % (self.name, vol))
        return vol, mul(c, 1.0 / vol)

    def computed_faces(self):
        """The project's rule (core/geometry/polyhedron.hpp): maximal sets of edge-connected
        coplanar triangles, numbered in the order of their lowest-numbered triangle."""
        edge_tris = {}
        for t, tri in enumerate(self.triangles):
            for k in range(3):
                e = tuple(sorted((tri[k], tri[(k + 1) % 3])))
                edge_tris.setdefault(e, []).append(t)
        normals = [unit(self.tri_normal(t)) for t in range(len(self.triangles))]
        face_of = [-1] * len(self.triangles)
        faces = []
        for seed in range(len(self.triangles)):
            if face_of[seed] >= 0:
                continue
            fid = len(faces)
            n0 = normals[seed]
            off = dot(n0, self.vertices[self.triangles[seed][0]])
            members, stack = [], [seed]
            face_of[seed] = fid
            while stack:
                t = stack.pop()
                members.append(t)
                tri = self.triangles[t]
                for k in range(3):
                    e = tuple(sorted((tri[k], tri[(k + 1) % 3])))
                    for o in edge_tris[e]:
                        if face_of[o] >= 0:
                            continue
                        if dot(normals[o], n0) < math.cos(1e-3):
                            continue
                        if any(abs(dot(n0, self.vertices[i]) - off) > 1e-9
                               for i in self.triangles[o]):
                            continue
                        face_of[o] = fid
                        stack.append(o)
            faces.append((sorted(members), n0, off))
        return faces

    def face_index(self, label):
        for i, f in enumerate(self.faces):
            if f[0] == label:
                return i
        raise GenError("%s has no face %s" % (self.name, label))

    def face_point(self, label):
        """A point on the face: the centroid of its largest triangle."""
        f = self.faces[self.face_index(label)]
        best = max(f[3], key=lambda t: (norm(self.tri_normal(t)), -t))
        a, b, c = self.tri_points(best)
        return mul(add(add(a, b), c), 1.0 / 3.0)

    def bounds(self):
        lo = tuple(min(v[i] for v in self.vertices) for i in range(3))
        hi = tuple(max(v[i] for v in self.vertices) for i in range(3))
        return lo, hi

    def stl(self):
        out = ["solid %s" % self.name]
        for t, tri in enumerate(self.triangles):
            n = unit(self.tri_normal(t))
            out.append("  facet normal %s %s %s" % tuple(fmt_stl(x) for x in n))
            out.append("    outer loop")
            for i in tri:
                out.append("      vertex %s %s %s" % tuple(fmt_stl(x) for x in self.vertices[i]))
            out.append("    endloop")
            out.append("  endfacet")
        out.append("endsolid %s" % self.name)
        return "\n".join(out) + "\n"


def fmt_stl(x):
    s = "%.9g" % x
    return "0" if s in ("-0", "0") else s


def extrusion(name, profile, length, axis, labels, cap_labels):
    """Prism of a counter-clockwise profile. axis 'z': profile (x, y), extruded z in
    [0, length]; axis 'x': profile (y, z), extruded x in [0, length]; axis 'y': profile (z, x),
    extruded y in [0, length] (each time (u, v, w) is right-handed). Side faces first, in
    profile order (side i from point i to point i + 1), then the cap at 0 and the cap at
    `length`."""
    def lift(uv, w):
        u, v = uv
        if axis == "z":
            return (u, v, w)
        if axis == "x":
            return (w, u, v)
        return (v, w, u)

    wdir = lift((0.0, 0.0), 1.0)
    area = sum(profile[i][0] * profile[(i + 1) % len(profile)][1] -
               profile[(i + 1) % len(profile)][0] * profile[i][1] for i in range(len(profile)))
    check(area > 0, "%s: profile must be counter-clockwise" % name)
    m = Mesh(name)
    for i in range(len(profile)):
        a, b = profile[i], profile[(i + 1) % len(profile)]
        d = (b[0] - a[0], b[1] - a[1])
        out2 = (d[1], -d[0])  # right of the direction of travel: outward for a CCW profile
        outward = unit(sub(lift(out2, 0.0), lift((0.0, 0.0), 0.0)))
        quad = [lift(a, 0.0), lift(b, 0.0), lift(b, length), lift(a, length)]
        m.add_polygon(quad, outward, labels[i])
    m.add_polygon([lift(p, 0.0) for p in profile], mul(wdir, -1.0), cap_labels[0])
    m.add_polygon([lift(p, length) for p in profile], wdir, cap_labels[1])
    return m


def finish_mesh(m, min_faces=0):
    vol, com = m.validate()
    faces = m.computed_faces()
    check(len(faces) == len(m.faces), "%s: %d polygons gave %d faces" % (
        m.name, len(m.faces), len(faces)))
    for i, (members, n, off) in enumerate(faces):
        check(members == m.faces[i][3], "%s: face %d (%s) numbering differs" % (
            m.name, i, m.faces[i][0]))
    check(len(faces) >= min_faces, "%s: only %d faces" % (m.name, len(faces)))
    return vol, com


# ---------------------------------------------------------------------------------------------
# The parts. Dimensions in metres.

MM = 0.001
CLEARANCE = 0.8 * MM  # where A sits in B but does not touch it

# Part A: a bar with a tongue under it and a chamfer along one top edge, extruded along x.
# Its frame is the assembly datum: the corner where its bottom (tongue bottom), the tongue's
# left side and the x = 0 end meet, so that those three planes are coordinate planes.
A_LENGTH = 0.060
A_TONGUE_W = 0.016
A_TONGUE_H = 0.008
A_LEFT = -0.012  # main body spans y in [A_LEFT, A_RIGHT]
A_RIGHT = 0.028
A_TOP = 0.048
A_CHAMFER = 0.010
A_PROFILE = [  # (y, z), counter-clockwise seen from +x
    (0.0, 0.0),
    (A_TONGUE_W, 0.0),
    (A_TONGUE_W, A_TONGUE_H),
    (A_RIGHT, A_TONGUE_H),
    (A_RIGHT, A_TOP - A_CHAMFER),
    (A_RIGHT - A_CHAMFER, A_TOP),
    (A_LEFT, A_TOP),
    (A_LEFT, A_TONGUE_H),
    (0.0, A_TONGUE_H),
]
A_LABELS = ["tongue_bottom", "tongue_right", "underside_right", "side_right", "chamfer", "top",
            "side_left", "underside_left", "tongue_left"]
A_CAPS = ["end_x0", "end_x1"]


def make_part_a():
    return extrusion("part_a", A_PROFILE, A_LENGTH, "x", A_LABELS, A_CAPS)


# Part B: a block with a groove A's tongue slides into, closed at one end. Its frame is the
# assembly datum too: the corner where the groove floor, the groove's y = 0 wall and its end
# wall meet. The groove is CLEARANCE wider than the tongue and CLEARANCE shallower, so A rests
# on the floor with its tongue and touches only the floor, one wall and the end wall.
B_GROOVE_W = A_TONGUE_W + CLEARANCE  # 0.0168
B_GROOVE_D = A_TONGUE_H - CLEARANCE  # 0.0072
B_GROOVE_L = 0.080
B_X0 = -0.020  # solid part before the groove end wall
# B is wider than A, so at the goal fingers holding A by its sides must stay above B's top:
# the upper part of A's sides suits the assembly, the lower part does not (what the grasp
# planner's back-projection of B must find out).
B_Y0 = -0.035
B_Y1 = 0.045
B_Z0 = -0.0178  # bottom; total height 0.025


def make_part_b():
    m = Mesh("part_b")
    w, d, L = B_GROOVE_W, B_GROOVE_D, B_GROOVE_L
    x0, y0, y1, z0 = B_X0, B_Y0, B_Y1, B_Z0
    m.add_polygon([(0, 0, 0), (L, 0, 0), (L, w, 0), (0, w, 0)], (0, 0, 1), "groove_floor")
    m.add_polygon([(0, 0, 0), (0, 0, d), (L, 0, d), (L, 0, 0)], (0, 1, 0), "groove_wall_y0")
    m.add_polygon([(x0, y0, d), (L, y0, d), (L, 0, d), (0, 0, d), (0, w, d), (L, w, d),
                   (L, y1, d), (x0, y1, d)], (0, 0, 1), "top")
    m.add_polygon([(0, 0, 0), (0, w, 0), (0, w, d), (0, 0, d)], (1, 0, 0), "groove_end_wall")
    m.add_polygon([(0, w, 0), (L, w, 0), (L, w, d), (0, w, d)], (0, -1, 0), "groove_wall_y1")
    m.add_polygon([(x0, y0, z0), (L, y0, z0), (L, y1, z0), (x0, y1, z0)], (0, 0, -1), "bottom")
    m.add_polygon([(x0, y0, z0), (L, y0, z0), (L, y0, d), (x0, y0, d)], (0, -1, 0), "side_y0")
    m.add_polygon([(x0, y1, z0), (L, y1, z0), (L, y1, d), (x0, y1, d)], (0, 1, 0), "side_y1")
    m.add_polygon([(x0, y0, z0), (x0, y1, z0), (x0, y1, d), (x0, y0, d)], (-1, 0, 0), "end_x0")
    m.add_polygon([(L, y0, z0), (L, y1, z0), (L, y1, d), (L, w, d), (L, w, 0), (L, 0, 0),
                   (L, 0, d), (L, y0, d)], (1, 0, 0), "end_x1")
    return m


def side_profile_prism(name, profile_xz, depth, shift):
    """A profile drawn in the (x, z) plane, extruded along y over `depth`, then shifted."""
    prof = [(z, x) for (x, z) in profile_xz]  # (u, v) = (z, x) for axis 'y'
    area = sum(prof[i][0] * prof[(i + 1) % len(prof)][1] -
               prof[(i + 1) % len(prof)][0] * prof[i][1] for i in range(len(prof)))
    if area < 0:
        prof = list(reversed(prof))
    labels = ["side_%d" % i for i in range(len(prof))]
    m = extrusion(name, prof, depth, "y", labels, ["end_y0", "end_y1"])
    return shift_mesh(m, shift, name)


def make_l_bracket():
    # An angle of 8 mm plate: a 50 mm leg on the table, a 40 mm leg up, 30 mm wide.
    t = 0.008
    return side_profile_prism(
        "l_bracket", [(0.0, 0.0), (0.050, 0.0), (0.050, t), (t, t), (t, 0.040), (0.0, 0.040)],
        0.030, (-0.025, -0.015, 0.0))


def make_wedge():
    # 60 mm long, 40 mm wide: 30 mm high over its first 20 mm, then a ramp down to 10 mm.
    return side_profile_prism(
        "wedge", [(0.0, 0.0), (0.060, 0.0), (0.060, 0.010), (0.020, 0.030), (0.0, 0.030)],
        0.040, (-0.030, -0.020, 0.0))


def make_t_block():
    # A 60 x 15 mm bar on a 20 mm stem 30 mm high, 30 mm deep.
    return side_profile_prism(
        "t_block", [(-0.010, 0.0), (0.010, 0.0), (0.010, 0.030), (0.030, 0.030), (0.030, 0.045),
                    (-0.030, 0.045), (-0.030, 0.030), (-0.010, 0.030)],
        0.030, (0.0, -0.015, 0.0))


def make_hex_prism():
    # Regular hexagon 40 mm across flats, 50 mm high, frame at the centre of its bottom.
    r = 0.020 / math.cos(PI / 6)
    prof = [(r * math.cos(PI / 3 * i), r * math.sin(PI / 3 * i)) for i in range(6)]
    labels = ["side_%d" % i for i in range(6)]
    return extrusion("hex_prism", prof, 0.050, "z", labels, ["bottom", "top"])


def shift_mesh(m, d, name):
    out = Mesh(name)
    for (label, n, off, tris, pts) in m.faces:
        out.add_polygon([add(p, d) for p in pts], n, label)
    return out


# ---------------------------------------------------------------------------------------------
# The arm: PUMA 560 standard DH parameters (Corke, Robotics Toolbox "puma560").

DH_A = [0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0]
DH_D = [0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0]
DH_ALPHA = [PI / 2, 0.0, -PI / 2, PI / 2, -PI / 2, 0.0]
# Joint limits in degrees: the published set of the Robotics Toolbox's Puma560 (Python
# rtb.models.DH.Puma560 and MATLAB mdl_puma560, after Wang & Chen, IEEE Trans. RA 7(4) 1991),
# in this table's zero convention, except joint 6: +-266 deg there, +-180 here, so that the
# inverse kinematics has one branch per wrist solution instead of two (a 2 pi copy).
LIMITS_DEG = [(-160, 160), (-45, 225), (-225, 45), (-110, 170), (-100, 100), (-180, 180)]
LIMITS = [(math.radians(lo), math.radians(hi)) for (lo, hi) in LIMITS_DEG]
VELOCITY = [1.5, 1.5, 1.5, 2.5, 2.5, 2.5]  # rad/s
EFFORT = [100.0, 180.0, 90.0, 25.0, 20.0, 20.0]  # N m, nominal (not used by the planner)
# Wrist centre to tool flange: 56.25 mm, the real PUMA 560's (d6 in Lee's DH table); Corke's
# model has d6 = 0 and leaves it to the tool transform.
FLANGE = 0.05625
HOME = [0.0, PI / 2, -PI / 2, 0.0, 0.0, 0.0]  # arm straight up (Corke's "qr")

SHOULDER_HEIGHT = 0.50  # above the table
PEDESTAL_H = 0.10
BASE_GAP = 0.001  # between the pedestal top and the arm's base plate: touching is not contact
BASE_POSE = Tf(p=(0.0, 0.0, SHOULDER_HEIGHT))


def joint_origin(k):
    """Origin of joint k (1-based) in the frame of link k-1: Tz(d) Tx(a) Rx(alpha) of DH
    row k-1 (identity for joint 1)."""
    if k == 1:
        return Tf()
    i = k - 2
    return tz(DH_D[i]) * tx(DH_A[i]) * rx(DH_ALPHA[i])


def tool0_origin():
    return tz(DH_D[5]) * tx(DH_A[5]) * rx(DH_ALPHA[5]) * tz(FLANGE)


def fk_links(q, base=BASE_POSE):
    """World frames of base_link, link1..link6 and tool0 (the URDF chain)."""
    frames = [base]
    t = base
    for k in range(1, 7):
        t = t * joint_origin(k) * rz(q[k - 1])
        frames.append(t)
    frames.append(t * tool0_origin())
    return frames


def fk_dh(q, base=BASE_POSE):
    t = base
    for i in range(6):
        t = t * rz(q[i]) * tz(DH_D[i]) * tx(DH_A[i]) * rx(DH_ALPHA[i])
    return t * tz(FLANGE)


def wrap(a):
    while a > PI:
        a -= 2 * PI
    while a <= -PI:
        a += 2 * PI
    return a


def within_limits(q):
    return all(LIMITS[i][0] - 1e-9 <= q[i] <= LIMITS[i][1] + 1e-9 for i in range(len(q)))


def into_limits(q):
    """Every copy of q (each joint moved by multiples of 2 pi) inside the limits."""
    out = [[]]
    for i, qi in enumerate(q):
        vals = [qi + 2 * PI * k for k in (-1, 0, 1)
                if LIMITS[i][0] - 1e-9 <= qi + 2 * PI * k <= LIMITS[i][1] + 1e-9]
        out = [o + [v] for o in out for v in vals]
    return out


def ik_wrist(w):
    """Joint 1-3 solutions placing the wrist centre at w (base frame)."""
    a2, a3, d3, d4 = DH_A[1], DH_A[2], DH_D[2], DH_D[3]
    px, py, pz = w
    rho = math.hypot(px, py)
    sols = []
    if rho < d3:
        return sols
    phi = math.atan2(py, px)
    l3 = math.hypot(a3, d4)
    gamma = math.atan2(d4, a3)
    for q1 in (phi + math.asin(d3 / rho), phi + PI - math.asin(d3 / rho)):
        q1 = wrap(q1)
        u = px * math.cos(q1) + py * math.sin(q1)
        v = pz
        c = (u * u + v * v - a2 * a2 - l3 * l3) / (2 * a2 * l3)
        if abs(c) > 1:
            continue
        for s in (1, -1):
            q3 = wrap(s * math.acos(c) - gamma)
            k1 = a2 + a3 * math.cos(q3) - d4 * math.sin(q3)
            k2 = a3 * math.sin(q3) + d4 * math.cos(q3)
            q2 = wrap(math.atan2(v, u) - math.atan2(k2, k1))
            sols.append((q1, q2, q3))
    return sols


def ik(target):
    """All solutions within the limits for a tool0 pose in the world frame."""
    t = BASE_POSE.inv() * target
    w = sub(t.p, mul(t.axis(2), FLANGE))
    out = []
    for (q1, q2, q3) in ik_wrist(w):
        t03 = Tf()
        for i, qi in enumerate((q1, q2, q3)):
            t03 = t03 * rz(qi) * tz(DH_D[i]) * tx(DH_A[i]) * rx(DH_ALPHA[i])
        m = mat_mul(mat_t(t03.r), t.r)  # = Rz(q4) Ry(-q5) Rz(q6)
        c5 = max(-1.0, min(1.0, m[2][2]))
        for s in (1, -1):
            b = s * math.acos(c5)  # b = -q5
            if abs(math.sin(b)) < 1e-9:
                if c5 < 0:
                    continue
                q4 = 0.0
                q6 = math.atan2(m[1][0], m[0][0])
            else:
                q4 = math.atan2(m[1][2] / math.sin(b), m[0][2] / math.sin(b))
                q6 = math.atan2(m[2][1] / math.sin(b), -m[2][0] / math.sin(b))
            q = [q1, q2, q3, wrap(q4), -b, wrap(q6)]
            got = fk_dh(q)
            err = norm(sub(got.p, target.p)) + sum(
                abs(got.r[i][j] - target.r[i][j]) for i in range(3) for j in range(3))
            check(err < 1e-9, "IK does not invert FK (error %g)" % err)
            out.extend(into_limits(q))
    return out


# Link geometry: (kind, size, xyz, rpy, material). box size = (x, y, z); cylinder size =
# (radius, length) along the primitive's z. Expressed in the URDF link frames: link k's frame
# is DH frame k-1 turned by q_k about its z, so link k holds the body between joint k and
# joint k + 1, which is at Tz(d_k) Tx(a_k) in it.
ALONG_Y = (PI / 2, 0.0, 0.0)  # turns a cylinder's axis from z onto y
Z_BASE_BOTTOM = -(SHOULDER_HEIGHT - PEDESTAL_H - BASE_GAP)  # -0.399
LINK_GEOMETRY = {
    "base_link": [  # the PUMA's trunk, standing on the pedestal
        ("cylinder", (0.12, 0.020), (0, 0, Z_BASE_BOTTOM + 0.010), (0, 0, 0), "dark"),
        ("cylinder", (0.09, -Z_BASE_BOTTOM - 0.020 - 0.160),
         (0, 0, (Z_BASE_BOTTOM + 0.020 - 0.160) / 2), (0, 0, 0), "grey"),
    ],
    "link1": [  # turret and shoulder housing (joint 2 axis is -y here)
        ("cylinder", (0.09, 0.159), (0, 0, -0.0795), (0, 0, 0), "cream"),
        ("cylinder", (0.09, 0.190), (0, -0.005, 0), ALONG_Y, "cream"),
    ],
    "link2": [  # upper arm, x from the shoulder to the elbow, z = joint 2 axis (lateral)
        ("cylinder", (0.045, 0.104), (0, 0, 0.153), (0, 0, 0), "grey"),
        ("cylinder", (0.085, 0.080), (0, 0, 0.245), (0, 0, 0), "cream"),
        ("box", (DH_A[1], 0.100, 0.070), (DH_A[1] / 2, 0, 0.245), (0, 0, 0), "cream"),
        ("cylinder", (0.060, 0.080), (DH_A[1], 0, 0.245), (0, 0, 0), "cream"),
    ],
    "link3": [  # forearm along +y from (a3, 0, d3), with its elbow hub about z
        ("cylinder", (0.055, 0.0935), (0, 0, 0.15675), (0, 0, 0), "cream"),
        ("box", (0.070, 0.335, 0.070), (DH_A[2], 0.1275, DH_D[2]), (0, 0, 0), "cream"),
    ],
    "link4": [  # wrist roll housing and the yoke that carries joint 5 (along y here)
        ("cylinder", (0.042, 0.078), (0, 0, 0.336), (0, 0, 0), "grey"),
        ("box", (0.070, 0.130, 0.012), (0, 0, 0.380), (0, 0, 0), "grey"),
        ("box", (0.070, 0.019, 0.085), (0, 0.0555, 0.4225), (0, 0, 0), "grey"),
        ("box", (0.070, 0.019, 0.085), (0, -0.0555, 0.4225), (0, 0, 0), "grey"),
    ],
    "link5": [  # wrist pitch housing about joint 5 (z here); the flange is along +y
        ("cylinder", (0.040, 0.089), (0, 0, 0), (0, 0, 0), "dark"),
    ],
    "link6": [  # tool flange
        ("cylinder", (0.032, 0.01375), (0, 0, FLANGE - 0.01375 / 2), (0, 0, 0), "dark"),
    ],
}
MATERIALS = {"cream": (0.93, 0.91, 0.84), "grey": (0.55, 0.56, 0.58), "dark": (0.25, 0.25, 0.27)}
LINK_NAMES = ["base_link", "link1", "link2", "link3", "link4", "link5", "link6"]


def f6(x):
    """A number as text: the short decimal when x is one up to rounding noise (sums of
    decimals), otherwise every digit (pi / 2 stays exact); integers without ".0"."""
    s = num(x)
    return s[:-2] if s.endswith(".0") else s


def xyz_rpy_attr(t):
    rpy = rpy_from_rot(t.r)
    return 'xyz="%s" rpy="%s"' % (" ".join(f6(c) for c in t.p), " ".join(f6(c) for c in rpy))


def make_urdf():
    lines = ['<?xml version="1.0"?>',
             '<!--',
             '  PUMA 560-class six-revolute arm, generated by scripts/gen_models.py (do not edit).',
             '',
             '  Kinematics: the standard Denavit-Hartenberg parameters of P. Corke\'s Robotics',
             '  Toolbox model "puma560" (T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)):',
             '     i   a [m]     d [m]     alpha     theta offset',
             ]
    alpha_txt = ["pi/2", "0", "-pi/2", "pi/2", "-pi/2", "0"]
    for i in range(6):
        lines.append('     %d   %-8s  %-8s  %-8s  0' % (i + 1, f6(DH_A[i]), f6(DH_D[i]),
                                                      alpha_txt[i]))
    lines += [
        '  Frames: link_k is DH frame k-1 turned by q_k about its z axis (so every joint axis',
        '  is z); joint k\'s origin is Tz(d_{k-1}) Tx(a_{k-1}) Rx(alpha_{k-1}); base_link is DH',
        '  frame 0, whose origin is the shoulder (d1 = 0). tool0 is DH frame 6 moved %s m' % f6(FLANGE),
        '  along z: the real PUMA 560\'s wrist-centre-to-flange distance (d6 = 56.25 mm in Lee\'s',
        '  table; Corke\'s model has d6 = 0 and leaves it to the tool transform). The gripper is',
        '  mounted on tool0 by the scene file, not here.',
        '',
        '  Joint limits (degrees, in this table\'s zero convention): [-160, 160], [-45, 225],',
        '  [-225, 45], [-110, 170], [-100, 100] for joints 1-5, the published set of the Robotics',
        '  Toolbox for Python\'s Puma560 (rtb.models.DH.Puma560, after Wang & Chen, IEEE Trans.',
        '  Robotics and Automation 7(4), 1991); joint 6 is +-266 there (the real wrist) and',
        '  [-180, 180] here, so that the IK has no 2 pi copies of a wrist solution. Velocity',
        '  limits %s rad/s (PUMA-class speeds);' % ", ".join(f6(v) for v in VELOCITY),
        '  efforts are nominal and unused.',
        '',
        '  Geometry: boxes and cylinders (the same in <visual> and <collision>): the trunk in',
        '  base_link (its plate ends %s m below the shoulder, %s m above the pedestal),' % (
            f6(-Z_BASE_BOTTOM), f6(BASE_GAP)),
        '  turret, upper arm, forearm, wrist roll yoke, wrist pitch housing and flange. At home',
        '  (arm straight up) no link touches a non-adjacent one.',
        '-->',
        '<robot name="puma560">']
    for name, rgb in sorted(MATERIALS.items()):
        lines.append('  <material name="%s"><color rgba="%s 1"/></material>' % (
            name, " ".join(f6(c) for c in rgb)))
    for link in LINK_NAMES:
        lines.append('  <link name="%s">' % link)
        for tag in ("visual", "collision"):
            for (kind, size, xyz, rpy, mat) in LINK_GEOMETRY[link]:
                lines.append('    <%s>' % tag)
                lines.append('      <origin xyz="%s" rpy="%s"/>' % (
                    " ".join(f6(c) for c in xyz), " ".join(f6(c) for c in rpy)))
                if kind == "box":
                    g = '<box size="%s"/>' % " ".join(f6(c) for c in size)
                else:
                    g = '<cylinder radius="%s" length="%s"/>' % (f6(size[0]), f6(size[1]))
                lines.append('      <geometry>%s</geometry>' % g)
                if tag == "visual":
                    lines.append('      <material name="%s"/>' % mat)
                lines.append('    </%s>' % tag)
        lines.append('  </link>')
    lines.append('  <link name="tool0"/>')
    for k in range(1, 7):
        lo, hi = LIMITS[k - 1]
        lines += ['  <joint name="joint%d" type="revolute">' % k,
                  '    <parent link="%s"/>' % LINK_NAMES[k - 1],
                  '    <child link="%s"/>' % LINK_NAMES[k],
                  '    <origin %s/>' % xyz_rpy_attr(joint_origin(k)),
                  '    <axis xyz="0 0 1"/>',
                  '    <limit lower="%s" upper="%s" velocity="%s" effort="%s"/>' % (
                      f6(lo), f6(hi), f6(VELOCITY[k - 1]), f6(EFFORT[k - 1])),
                  '  </joint>']
    lines += ['  <joint name="tool0_joint" type="fixed">',
              '    <parent link="link6"/>',
              '    <child link="tool0"/>',
              '    <origin %s/>' % xyz_rpy_attr(tool0_origin()),
              '  </joint>',
              '</robot>']
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# Oriented boxes and the separating-axis test, for the script's own layout checks (boxes
# bound cylinders and meshes, so the checks are conservative).

class Obb:
    def __init__(self, tf, half, name):
        self.tf, self.half, self.name = tf, tuple(half), name

    def corners(self):
        out = []
        for sx in (-1, 1):
            for sy in (-1, 1):
                for sz in (-1, 1):
                    out.append(self.tf.apply((sx * self.half[0], sy * self.half[1],
                                              sz * self.half[2])))
        return out


def obb_gap(a, b):
    """A lower bound on the distance between two boxes (negative when they overlap)."""
    axes = [a.tf.axis(i) for i in range(3)] + [b.tf.axis(i) for i in range(3)]
    for i in range(3):
        for j in range(3):
            c = cross(a.tf.axis(i), b.tf.axis(j))
            if norm(c) > 1e-9:
                axes.append(unit(c))
    best = -1e9
    ca, cb = a.corners(), b.corners()
    for ax in axes:
        pa = [dot(ax, p) for p in ca]
        pb = [dot(ax, p) for p in cb]
        best = max(best, min(pb) - max(pa), min(pa) - max(pb))
    return best


def primitive_obb(link_tf, prim, name):
    kind, size, xyz, rpy, _ = prim
    tf = link_tf * Tf.xyz_rpy(xyz, rpy)
    if kind == "box":
        return Obb(tf, [s / 2 for s in size], name)
    return Obb(tf, (size[0], size[0], size[1] / 2), name)


def arm_obbs(q):
    frames = fk_links(q)
    out = []
    for li, link in enumerate(LINK_NAMES):
        for prim in LINK_GEOMETRY[link]:
            out.append((li, primitive_obb(frames[li], prim, link)))
    return out, frames


# ---------------------------------------------------------------------------------------------
# The workcell.

GRIPPER = {
    "mount_pose": ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
    "opening": (0.0, 0.08),
    "finger": (0.02, 0.012, 0.06),
    "cross_piece": (0.03, 0.12, 0.02),
    "force_sensor": (0.06, 0.06, 0.03),
    "grip_depth": 0.015,
}
GRIPPER_LEN = GRIPPER["force_sensor"][2] + GRIPPER["cross_piece"][2] + GRIPPER["finger"][2]
GRIP_IN_TOOL = GRIPPER_LEN - GRIPPER["grip_depth"]  # grip point on z of tool0 (mount = I)


def gripper_obbs(tool, opening):
    fs, cp, fi = GRIPPER["force_sensor"], GRIPPER["cross_piece"], GRIPPER["finger"]
    out = [Obb(tool * tz(fs[2] / 2), [s / 2 for s in fs], "gripper/force_sensor"),
           Obb(tool * tz(fs[2] + cp[2] / 2), [s / 2 for s in cp], "gripper/cross_piece")]
    zf = fs[2] + cp[2] + fi[2] / 2
    for sgn in (1, -1):
        out.append(Obb(tool * Tf(p=(0.0, sgn * (opening / 2 + fi[1] / 2), zf)),
                       [s / 2 for s in fi], "gripper/finger"))
    return out


# Range finder: optical frame (z along the view, x right, y down) looking straight down from
# RF_HEIGHT above the V-area's centre; image right = world -y, image down = world -x (the
# robot's side of the table is at the bottom of the image).
V_MIN = (0.38, -0.22, 0.0)
V_MAX = (0.68, 0.22, 0.25)
V_CENTER = tuple((V_MIN[i] + V_MAX[i]) / 2 for i in range(3))
RF_HEIGHT = 1.10
RF_POSE = Tf([[0, -1, 0], [-1, 0, 0], [0, 0, -1]], (V_CENTER[0], V_CENTER[1], RF_HEIGHT))
RF = {"width": 640, "height": 480, "fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5,
      "min_range": 0.4, "max_range": 2.0, "noise_sigma": 0.0005}
REGRASP_MIN = (0.22, -0.52, 0.0)
REGRASP_MAX = (0.46, -0.32, 0.25)
CEILING_Z = 1.80
RF_BOX = (0.12, 0.30, 0.10)  # (x, y, z) in the world
RF_BOX_BOTTOM = RF_HEIGHT + 0.005

TABLE_X = (-0.35, 1.10)
TABLE_Y = (-0.75, 0.75)
TABLE_T = 0.05


def box_body(name, role, size, center, color, yaw=0.0):
    return {"name": name, "role": role, "shape": {"box": list(size)},
            "pose": (tuple(center), (0.0, 0.0, yaw)), "color": color}


def mesh_body(name, role, mesh, xyz, yaw, color):
    return {"name": name, "role": role, "shape": {"mesh": "../parts/%s.stl" % mesh, "scale": 1},
            "pose": (tuple(xyz), (0.0, 0.0, yaw)), "color": color}


def part_pose_from_center(center_local, center_world, yaw):
    """Pose (xyz, yaw) of a part frame that puts the local point `center_local` at
    `center_world` (x, y) with the part resting on the table (frame z = 0)."""
    c, s = math.cos(yaw), math.sin(yaw)
    x = center_world[0] - (c * center_local[0] - s * center_local[1])
    y = center_world[1] - (s * center_local[0] + c * center_local[1])
    return (round(x, 6), round(y, 6), 0.0)


A_YAW = 0.5
A_CENTER_LOCAL = (A_LENGTH / 2, (A_LEFT + A_RIGHT) / 2)
A_XYZ = part_pose_from_center(A_CENTER_LOCAL, (0.53, -0.03), A_YAW)
B_XYZ = (0.40, 0.42, -B_Z0)  # B's datum is at groove-floor height: its bottom on the table
B_YAW = 0.0
A_GOAL_IN_B = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # both frames are the assembly datum
# Lowest grip point on A's sides (A's frame) whose fingers clear B's top by 5 mm at the goal.
SIDE_GRASP_MIN_Z = B_GROOVE_D + 0.005 + GRIPPER["grip_depth"]


def a_local_to_world(p):
    c, s = math.cos(A_YAW), math.sin(A_YAW)
    return (A_XYZ[0] + c * p[0] - s * p[1], A_XYZ[1] + s * p[0] + c * p[1], A_XYZ[2] + p[2])


def offset_along_a(d_x, d_y):
    """World (x, y) of A's centre moved by (d_x, d_y) in A's axes."""
    cx, cy = A_CENTER_LOCAL
    p = a_local_to_world((cx + d_x, cy + d_y, 0.0))
    return (round(p[0], 6), round(p[1], 6))


def make_bodies():
    tcx = (TABLE_X[0] + TABLE_X[1]) / 2
    tsx = TABLE_X[1] - TABLE_X[0]
    tsy = TABLE_Y[1] - TABLE_Y[0]
    rf_top = RF_BOX_BOTTOM + RF_BOX[2]
    c1 = offset_along_a(0.030 + 0.060 + 0.025, 0.0)    # beyond A's x = L end
    c2 = offset_along_a(0.0, -(0.020 + 0.055 + 0.0175))  # beside A's left side
    bodies = [
        box_body("table", "obstacle", (tsx, tsy, TABLE_T), (tcx, 0.0, -TABLE_T / 2),
                 [0.62, 0.52, 0.40]),
        box_body("pedestal", "obstacle", (0.30, 0.30, PEDESTAL_H), (0.0, 0.0, PEDESTAL_H / 2),
                 [0.35, 0.35, 0.38]),
        box_body("ceiling", "obstacle", (tsx, tsy, 0.05), (tcx, 0.0, CEILING_Z + 0.025),
                 [0.85, 0.85, 0.88]),
        box_body("range_finder", "obstacle", RF_BOX,
                 (V_CENTER[0], V_CENTER[1], RF_BOX_BOTTOM + RF_BOX[2] / 2), [0.15, 0.20, 0.45]),
        box_body("range_finder_mount", "obstacle", (0.04, 0.04, CEILING_Z - rf_top),
                 (V_CENTER[0], V_CENTER[1], (rf_top + CEILING_Z) / 2), [0.45, 0.45, 0.48]),
        box_body("laser_camera", "obstacle", (0.10, 0.14, 0.24), (0.82, 0.42, 0.12),
                 [0.20, 0.30, 0.50]),
        mesh_body("A", "part", "part_a", A_XYZ, A_YAW, [0.85, 0.35, 0.20]),
        mesh_body("B", "part", "part_b", B_XYZ, B_YAW, [0.25, 0.55, 0.30]),
        box_body("clutter_1", "clutter", (0.05, 0.04, 0.08), (c1[0], c1[1], 0.04),
                 [0.60, 0.60, 0.25], A_YAW + 0.3),
        box_body("clutter_2", "clutter", (0.09, 0.035, 0.04), (c2[0], c2[1], 0.02),
                 [0.50, 0.30, 0.55], A_YAW - 0.2),
        mesh_body("clutter_3", "clutter", "hex_prism", (0.43, 0.14, 0.0), 0.2, [0.40, 0.45, 0.60]),
    ]
    return bodies


def body_obb(body, meshes):
    (xyz, rpy) = body["pose"]
    tf = Tf.xyz_rpy(xyz, rpy)
    if "box" in body["shape"]:
        return Obb(tf, [s / 2 for s in body["shape"]["box"]], body["name"])
    mesh = meshes[os.path.basename(body["shape"]["mesh"])[:-4]]
    lo, hi = mesh.bounds()
    c = tuple((lo[i] + hi[i]) / 2 for i in range(3))
    return Obb(tf * Tf(p=c), [(hi[i] - lo[i]) / 2 for i in range(3)], body["name"])


def project(p_world):
    p = RF_POSE.inv().apply(p_world)
    return (RF["fx"] * p[0] / p[2] + RF["cx"], RF["fy"] * p[1] / p[2] + RF["cy"], p[2])


def down_tool(grip_point, yaw):
    """tool0 pose putting the grip point at `grip_point`, approach straight down, jaws
    closing along (cos yaw, sin yaw, 0)."""
    # Gripper axes in the world: z = down, y = closing direction, x = y cross z.
    y = (math.cos(yaw), math.sin(yaw), 0.0)
    z = (0.0, 0.0, -1.0)
    x = cross(y, z)
    r = [[x[i], y[i], z[i]] for i in range(3)]
    return Tf(r, sub(grip_point, mul(z, GRIP_IN_TOOL)))


def grid(lo, hi, n):
    return [lo + (hi - lo) * i / (n - 1) for i in range(n)]


def arm_clear(q, obstacles, opening=0.05):
    """No link (but the base) or gripper box overlaps an obstacle, and no two non-adjacent
    links overlap (links as lists of bounding boxes; the gripper counts as link 7)."""
    obbs, frames = arm_obbs(q)
    parts = obbs + [(7, o) for o in gripper_obbs(frames[7], opening)]
    for (li, o) in parts:
        if li >= 1 and any(obb_gap(o, w) <= 0.0 for w in obstacles):
            return False
    for i in range(len(parts)):
        for j in range(i + 1, len(parts)):
            if abs(parts[i][0] - parts[j][0]) > 1 and obb_gap(parts[i][1], parts[j][1]) <= 0.0:
                return False
    return True


def run_checks(meshes, bodies, report):
    # URDF chain = DH chain.
    for q in (HOME, [0.1, -0.4, 0.7, -1.1, 0.5, 2.0], [0.0] * 6):
        a, b = fk_links(q)[-1], fk_dh(q)
        check(norm(sub(a.p, b.p)) < 1e-12, "URDF chain and DH table disagree")
    home = fk_links(HOME)
    report["home_wrist"] = home[5].p
    report["home_tool0"] = home[7].p

    # Arm at home: no non-adjacent link pair overlaps, and nothing touches the world.
    links, _ = arm_obbs(HOME)
    tool = home[7]
    grip = [(7, o) for o in gripper_obbs(tool, GRIPPER["opening"][1])]
    parts = links + grip
    min_self = 1e9
    for i in range(len(parts)):
        for j in range(i + 1, len(parts)):
            li, lj = parts[i][0], parts[j][0]
            if abs(li - lj) <= 1:
                continue
            g = obb_gap(parts[i][1], parts[j][1])
            check(g > 0.0, "arm at home: %s overlaps %s" % (parts[i][1].name, parts[j][1].name))
            min_self = min(min_self, g)
    report["home_self_gap"] = min_self
    world = [body_obb(b, meshes) for b in bodies]
    min_world = 1e9
    for (_, o) in parts:
        for w in world:
            g = obb_gap(o, w)
            check(g > 0.0, "arm at home: %s overlaps %s (gap %g)" % (o.name, w.name, g))
            min_world = min(min_world, g)
    report["home_world_gap"] = min_world

    # Bodies: no two overlap (resting contact allowed), and every resting body rests.
    for i in range(len(world)):
        for j in range(i + 1, len(world)):
            g = obb_gap(world[i], world[j])
            check(g > -1e-12, "%s overlaps %s (%g)" % (world[i].name, world[j].name, g))
    gaps = {}
    a_obb = world[[b["name"] for b in bodies].index("A")]
    for w in world:
        if w.name.startswith("clutter"):
            gaps[w.name] = obb_gap(a_obb, w)
            check(gaps[w.name] > 0.04, "%s too close to A (%g)" % (w.name, gaps[w.name]))
    report["clutter_gaps"] = gaps

    # V-area inside the field of view; A, clutter inside the V-area, B and the regrasp area
    # outside it; the regrasp area free.
    for x in (V_MIN[0], V_MAX[0]):
        for y in (V_MIN[1], V_MAX[1]):
            for z in (V_MIN[2], V_MAX[2]):
                u, v, d = project((x, y, z))
                check(0 <= u <= RF["width"] - 1 and 0 <= v <= RF["height"] - 1,
                      "V-area corner %r outside the image (%g, %g)" % ((x, y, z), u, v))
                check(RF["min_range"] < d < RF["max_range"], "V-area corner depth %g" % d)
    report["fov_footprint"] = [project(p)[:2] for p in ((V_MIN[0], V_MIN[1], 0.0),
                                                          (V_MAX[0], V_MAX[1], 0.0))]
    for w in world:
        cs = w.corners()
        in_v = all(V_MIN[i] - 1e-9 <= c[i] <= V_MAX[i] + 1e-9 for c in cs for i in range(3))
        name = w.name
        if name == "A" or name.startswith("clutter"):
            check(in_v, "%s is not inside the V-area" % name)
        regrasp_overlap = all(max(c[i] for c in cs) > REGRASP_MIN[i] + 1e-9 and
                              min(c[i] for c in cs) < REGRASP_MAX[i] - 1e-9 for i in range(3))
        check(not regrasp_overlap, "%s is in the regrasp area" % name)
        if name == "B":
            v_overlap = all(max(c[i] for c in cs) > V_MIN[i] and min(c[i] for c in cs) < V_MAX[i]
                            for i in range(3))
            check(not v_overlap, "B overlaps the V-area")

    # Reach: the gripper pointing down at grasp heights over the V-area, the regrasp area and
    # B's slot, every closing direction; and the wrist centre 0.25 m above every point of the
    # V-area and of B's slot.
    obstacles = [w for w, b in zip(world, bodies) if b["role"] == "obstacle"]
    worst = {"margin": 1e9}

    def reach(p, what, yaws=(0.0, PI / 4, PI / 2, 3 * PI / 4), clear=True):
        for yaw in yaws:
            sols = ik(down_tool(p, yaw))
            check(sols, "%s: no IK solution for the gripper down at %r, yaw %g" % (what, p, yaw))
            if clear:
                ok = False
                for q in sols:
                    if arm_clear(q, obstacles):
                        ok = True
                        break
                check(ok, "%s: every IK solution at %r yaw %g collides" % (what, p, yaw))

    def wrist_margin(w_world, what):
        w = BASE_POSE.inv().apply(w_world)
        sols = [c for s in ik_wrist(w) for c in into_limits(s)]
        check(sols, "%s: the wrist cannot reach %r" % (what, w_world))
        rho = math.hypot(w[0], w[1])
        r = math.sqrt(rho * rho - DH_D[2] ** 2 + w[2] ** 2)
        m = DH_A[1] + math.hypot(DH_A[2], DH_D[3]) - r
        if m < worst["margin"]:
            worst.update(margin=m, where=what, point=w_world)

    grasp_z = (0.025, 0.06)
    for x in grid(V_MIN[0], V_MAX[0], 5):
        for y in grid(V_MIN[1], V_MAX[1], 5):
            for z in grasp_z:
                reach((x, y, z), "V-area")
            for z in grid(V_MIN[2], V_MAX[2], 3):
                wrist_margin((x, y, z + 0.25), "V-area + 0.25")
    for x in grid(REGRASP_MIN[0], REGRASP_MAX[0], 3):
        for y in grid(REGRASP_MIN[1], REGRASP_MAX[1], 3):
            for z in grasp_z:
                reach((x, y, z), "regrasp area")
    slot = []
    for gx in grid(0.0, B_GROOVE_L, 5):
        for gy in grid(0.0, B_GROOVE_W, 2):
            slot.append((B_XYZ[0] + gx, B_XYZ[1] + gy, B_XYZ[2]))
    for p in slot:
        wrist_margin(add(p, (0, 0, 0.25)), "B slot + 0.25")
        reach(add(p, (0, 0, 0.028)), "B slot")
    report["reach_margin"] = worst

    # The assembly grasp: A held across its sides (jaws along A's y) at the goal and where it
    # lies now.
    grasp_local = (A_LENGTH / 2, (A_LEFT + A_RIGHT) / 2, A_TOP - 0.010)
    goal = (B_XYZ[0] + grasp_local[0], B_XYZ[1] + grasp_local[1], B_XYZ[2] + grasp_local[2])
    reach(goal, "assembly grasp at the goal", yaws=(B_YAW + PI / 2,))
    reach(a_local_to_world(grasp_local), "assembly grasp at A", yaws=(A_YAW + PI / 2,))
    report["grasp_a_q"] = ik(down_tool(a_local_to_world(grasp_local), A_YAW + PI / 2))[0]

    # The side grasp (jaws along A's y, closed on A's 0.04 m) clears B at the goal when it
    # holds A high enough (SIDE_GRASP_MIN_Z up), and clears the table where A lies now.
    b_obb = world[[bd["name"] for bd in bodies].index("B")]
    table_obb = world[[bd["name"] for bd in bodies].index("table")]
    width = A_RIGHT - A_LEFT
    for gx in (0.01, A_LENGTH / 2, A_LENGTH - 0.01):
        for gz in (SIDE_GRASP_MIN_Z, A_TOP - A_CHAMFER - 0.002):
            local = (gx, (A_LEFT + A_RIGHT) / 2, gz)
            at_goal = (B_XYZ[0] + local[0], B_XYZ[1] + local[1], B_XYZ[2] + local[2])
            for box in gripper_obbs(down_tool(at_goal, B_YAW + PI / 2), width):
                check(obb_gap(box, b_obb) > 0.004, "side grasp at the goal hits B (%s)" % box.name)
            here = a_local_to_world(local)
            for box in gripper_obbs(down_tool(here, A_YAW + PI / 2), width):
                check(obb_gap(box, table_obb) > 0.004, "side grasp hits the table")


# ---------------------------------------------------------------------------------------------
# Output formats.

def num(x):
    if isinstance(x, int) and not isinstance(x, bool):
        return str(x)
    x = float(x)
    short = float("%.12g" % x)
    v = short if abs(short - x) < 1e-14 else x
    if v == 0:
        v = 0.0
    return repr(v)


def to_json(v, indent=0):
    pad = "  " * indent
    if isinstance(v, dict):
        if not v:
            return "{}"
        items = ['%s  "%s": %s' % (pad, k, to_json(x, indent + 1)) for k, x in v.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(v, (list, tuple)):
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            return "[" + ", ".join(num(x) for x in v) + "]"
        if all(isinstance(x, dict) and len(x) <= 3 and all(
                not isinstance(y, (dict, list, tuple)) or
                (isinstance(y, (list, tuple)) and all(isinstance(z, (int, float)) for z in y))
                for y in x.values()) for x in v):
            return "[\n" + ",\n".join(pad + "  " + compact(x) for x in v) + "\n" + pad + "]"
        return "[\n" + ",\n".join(pad + "  " + to_json(x, indent + 1) for x in v) + "\n" + pad + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return num(v)
    return '"%s"' % v


def compact(v):
    if isinstance(v, dict):
        return "{" + ", ".join('"%s": %s' % (k, compact(x)) for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(compact(x) for x in v) + "]"
    return to_json(v)


def pose_json(xyz, rpy):
    return {"xyz": [float(c) for c in xyz], "rpy": [float(c) for c in rpy]}


def tf_pose_json(tf):
    return pose_json(tf.p, rpy_from_rot(tf.r))


def workcell_fields():
    """Robot, gripper, range finder and V-area: the same in every bundled scene."""
    return {
        "robot": {
            "urdf": "../robots/puma560/puma560.urdf",
            "base_pose": pose_json(BASE_POSE.p, (0.0, 0.0, 0.0)),
            "tool_link": "tool0",
            "home": [float(q) for q in HOME],
        },
        "gripper": {
            "mount_pose": pose_json(*GRIPPER["mount_pose"]),
            "opening": list(GRIPPER["opening"]),
            "finger": {"size": list(GRIPPER["finger"])},
            "cross_piece": {"size": list(GRIPPER["cross_piece"])},
            "force_sensor": {"size": list(GRIPPER["force_sensor"])},
            "grip_depth": GRIPPER["grip_depth"],
        },
        "range_finder": dict([("pose", tf_pose_json(RF_POSE))] + [(k, v) for k, v in RF.items()]),
        "v_area": {"min": list(V_MIN), "max": list(V_MAX)},
    }


def make_scene(bodies, name="figure1"):
    scene = {
        "format": "handey-scene/1",
        "name": name,
        **workcell_fields(),
        "regrasp_area": {"min": list(REGRASP_MIN), "max": list(REGRASP_MAX)},
        "frames": [{"name": "A_goal", "parent": "B", "pose": pose_json(*A_GOAL_IN_B)}],
        "bodies": [],
    }
    for b in bodies:
        shape = dict(b["shape"])
        if "box" in shape:
            shape = {"box": [float(c) for c in shape["box"]]}
        scene["bodies"].append({"name": b["name"], "role": b["role"], "shape": shape,
                                "pose": pose_json(*b["pose"]), "color": b["color"]})
    return to_json_scene(scene)


def to_json_scene(scene):
    """The scene with small objects (poses, boxes) on one line each."""
    def small(v):
        return isinstance(v, dict) and all(
            isinstance(x, (int, float, str)) or (isinstance(x, list) and all(
                isinstance(y, (int, float)) for y in x)) for x in v.values())

    def render(v, indent):
        pad = "  " * indent
        if isinstance(v, dict):
            if small(v) and indent > 1:
                return compact(v)
            items = []
            for k, x in v.items():
                if (k == "bodies" or k == "frames") and not x:
                    items.append('%s  "%s": []' % (pad, k))
                elif k == "bodies" or k == "frames":
                    inner = ",\n".join(pad + "    " + compact(b) for b in x)
                    items.append('%s  "%s": [\n%s\n%s  ]' % (pad, k, inner, pad))
                else:
                    items.append('%s  "%s": %s' % (pad, k, render(x, indent + 1)))
            return "{\n" + ",\n".join(items) + "\n" + pad + "}"
        return to_json(v, indent)

    return render(scene, 0) + "\n"


def make_tasks(meshes):
    a, b = meshes["part_a"], meshes["part_b"]
    rel = [("against", "tongue_bottom", "groove_floor", None),
           ("against", "tongue_left", "groove_wall_y0", None),
           ("parallel", "top", "top", "same"),
           ("against", "end_x0", "groove_end_wall", None)]
    by_index, by_point = [], []
    for (kind, fa, fb, sense) in rel:
        r1 = {"type": kind, "a": {"face": a.face_index(fa)}, "b": {"face": b.face_index(fb)}}
        r2 = {"type": kind,
              "a": {"point": list(a.face_point(fa)), "normal": list(a.faces[a.face_index(fa)][1])},
              "b": {"point": list(b.face_point(fb)), "normal": list(b.faces[b.face_index(fb)][1])}}
        if sense:
            r1["sense"] = sense
            r2["sense"] = sense
        by_index.append(r1)
        by_point.append(r2)

    def task(relations):
        lines = ['{', '  "format": "handey-task/1",', '  "steps": [', '    {',
                 '      "place": "A",', '      "on": "B",', '      "relations": [']
        lines.append(",\n".join("        " + compact(r) for r in relations))
        lines += ['      ]', '    }', '  ]', '}']
        return "\n".join(lines) + "\n"

    return task(by_index), task(by_point), rel


# ---------------------------------------------------------------------------------------------
# README.

def face_table(m):
    rows = ["| face | name | outward normal | point on it |", "|---|---|---|---|"]
    for i, (label, n, off, tris, pts) in enumerate(m.faces):
        p = m.face_point(label)
        rows.append("| %d | %s | (%s) | (%s) |" % (i, label, ", ".join(num(c) for c in n),
                                                   ", ".join(num(round(c, 6)) for c in p)))
    return "\n".join(rows)


def make_readme(meshes, bodies, rel, report):
    a, b = meshes["part_a"], meshes["part_b"]
    lines = []
    w = lines.append
    w("# The bundled workcell (the paper's Figure 1)")
    w("")
    w("Everything here is generated by `scripts/gen_models.py` (Python 3, standard library")
    w("only, deterministic). Do not edit these files by hand; change the script and run")
    w("")
    w("```sh")
    w("python3 scripts/gen_models.py          # rewrite models/")
    w("python3 scripts/gen_models.py --check  # exit 1 if models/ is not what the script writes")
    w("```")
    w("")
    w("The script also checks what it writes (closed outward meshes, face numbering, URDF chain")
    w("= DH table, reach, no overlaps, field of view) and fails instead of writing a bad")
    w("workcell. `tests/core/models/models_test.cpp` checks the same through the C++ loaders.")
    w("Lengths in metres, angles in radians; poses are `{\"xyz\", \"rpy\"}` (URDF convention).")
    w("")
    w("## Files")
    w("")
    w("| file | what |")
    w("|---|---|")
    w("| `robots/puma560/puma560.urdf` | PUMA 560-class arm: 6 revolute joints from the standard DH table below, box and cylinder links, `tool0` flange frame |")
    w("| `scenes/figure1.scene.json` | the workcell: robot, gripper, range finder, V-area, regrasp area, bodies, frame `A_goal` |")
    w("| `parts/part_a.stl` | part A, the part to assemble (11 planar faces) |")
    w("| `parts/part_b.stl` | part B, the sub-assembly with the groove A fits into (10 faces) |")
    w("| `parts/l_bracket.stl`, `wedge.stl`, `t_block.stl`, `hex_prism.stl` | more polyhedral parts for later tasks (`hex_prism` is also clutter_3 in the scene) |")
    w("| `tasks/figure1.task.json` | PLACE A ON B with the relations of Figure 2 plus one that fixes the last translation, by face index |")
    w("| `tasks/figure1_points.task.json` | the same relations with each face given as point and outward normal in the part's frame |")
    w("")
    w("All meshes are ASCII STL, closed, manifold and outward, written polygon by polygon: the")
    w("triangles of each planar face are contiguous, so face i (the project's numbering: faces in")
    w("the order of their lowest-numbered triangle, core/geometry/polyhedron.hpp) is the i-th")
    w("polygon the script writes.")
    w("")
    w("## The arm")
    w("")
    w("Standard Denavit-Hartenberg parameters of P. Corke's Robotics Toolbox model `puma560`")
    w("(T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), theta offsets 0):")
    w("")
    w("| joint | a | d | alpha | limits (deg) | velocity (rad/s) |")
    w("|---|---|---|---|---|---|")
    alpha_txt = ["pi/2", "0", "-pi/2", "pi/2", "-pi/2", "0"]
    for i in range(6):
        w("| %d | %s | %s | %s | [%d, %d] | %s |" % (i + 1, num(DH_A[i]), num(DH_D[i]), alpha_txt[i],
                                                  LIMITS_DEG[i][0], LIMITS_DEG[i][1],
                                                  num(VELOCITY[i])))
    w("")
    w("* Limits: joints 1-5 are the published set of the Robotics Toolbox for Python's")
    w("  `Puma560` (`rtb.models.DH.Puma560`, which takes them from Wang & Chen, IEEE Trans.")
    w("  Robotics and Automation 7(4), 1991), in this table's zero convention. Joint 6 turns")
    w("  +-266 deg there (the real wrist) and [-180, 180] here, so that inverse kinematics has")
    w("  no 2 pi copies of a wrist solution; a parallel-jaw gripper loses nothing by it. Note")
    w("  that joint 3's [-225, 45] is what lets the elbow stay up while the wrist reaches down")
    w("  to the table (A is grasped from above at q = [%s]); a symmetric [-135, 135] would not." % (
        ", ".join("%.3f" % x for x in report["grasp_a_q"])))
    w("  Velocities are PUMA-class, efforts nominal (unused).")
    w("* Frames: `link_k` is DH frame k-1 turned by q_k about its z (all joint axes are z);")
    w("  joint k's origin is Tz(d_{k-1}) Tx(a_{k-1}) Rx(alpha_{k-1}). `base_link` is DH frame 0,")
    w("  at the shoulder (d1 = 0). `tool0` is DH frame 6 moved %s m along z, the real" % num(FLANGE))
    w("  PUMA 560's wrist-centre-to-flange distance (d6 = 56.25 mm in Lee's table; Corke's")
    w("  model puts it in the tool transform). The gripper is mounted on `tool0` by the scene.")
    w("* q = 0 is Corke's `qz` (upper arm horizontal forward, forearm up). Home")
    w("  `[0, pi/2, -pi/2, 0, 0, 0]` is Corke's `qr`: the arm straight up, gripper pointing up")
    w("  (wrist centre at (%s), tool0 at (%s) in the world)." % (
        ", ".join(num(round(c, 4)) for c in report["home_wrist"]),
        ", ".join(num(round(c, 4)) for c in report["home_tool0"])))
    w("* Geometry: trunk (in `base_link`, standing %s m above the pedestal so that resting" % num(BASE_GAP))
    w("  is not reported as contact), turret with the shoulder housing, upper arm beside the")
    w("  turret (lateral 0.205-0.285 m along the joint-2 axis), forearm at the DH offset d3,")
    w("  wrist-roll yoke, wrist-pitch housing, flange. At home no link overlaps a non-adjacent")
    w("  link (smallest gap between bounding boxes %s m) or the world (%s m)." % (
        num(round(report["home_self_gap"], 4)), num(round(report["home_world_gap"], 4))))
    w("* The robot's `base_pose` puts the shoulder %s m above the table, at the world's x-y" % num(SHOULDER_HEIGHT))
    w("  origin, facing +x.")
    w("")
    w("## The gripper")
    w("")
    w("Mounted on `tool0` with the identity (z = approach, jaws close along y; sizes x, y, z):")
    w("")
    w("* force sensor %s, cross-piece %s, fingers %s;" % (
        list(GRIPPER["force_sensor"]), list(GRIPPER["cross_piece"]), list(GRIPPER["finger"])))
    w("* opening %s m (inner finger faces at y = +-opening / 2);" % list(GRIPPER["opening"]))
    w("* grip point %s m above the finger tips, i.e. %s m from the flange; the gripper is %s m" % (
        num(GRIPPER["grip_depth"]), num(round(GRIP_IN_TOOL, 6)), num(round(GRIPPER_LEN, 6))))
    w("  long.")
    w("")
    w("## Layout")
    w("")
    w("World origin on the table top (z = 0 is the table surface), x away from the robot, z up.")
    w("")
    w("| body | role | shape | position (xyz) | yaw |")
    w("|---|---|---|---|---|")
    for bd in bodies:
        shape = ("box %s" % "x".join(num(c) for c in bd["shape"]["box"])) if "box" in bd["shape"] \
            else bd["shape"]["mesh"].split("/")[-1]
        w("| %s | %s | %s | (%s) | %s |" % (bd["name"], bd["role"], shape,
                                             ", ".join(num(c) for c in bd["pose"][0]),
                                             num(round(bd["pose"][1][2], 6))))
    w("")
    w("* V-area (box): min %s, max %s; A and the clutter are in it, B is outside it." % (list(V_MIN), list(V_MAX)))
    w("* Regrasp area (free box on the table): min %s, max %s." % (list(REGRASP_MIN), list(REGRASP_MAX)))
    w("* Ceiling at z = %s: the arm's full reach (shoulder + %s m with the gripper) ends at" % (
        num(CEILING_Z), num(round(DH_A[1] + math.hypot(DH_A[2], DH_D[3]) + FLANGE + GRIPPER_LEN, 3))))
    w("  z = %s." % num(round(SHOULDER_HEIGHT + DH_A[1] + math.hypot(DH_A[2], DH_D[3]) + FLANGE +
                           GRIPPER_LEN, 3)))
    w("* Range finder: optical frame at (%s), looking straight down (image right = world -y," % (
        ", ".join(num(c) for c in RF_POSE.p)))
    w("  image down = world -x), 640 x 480, fx = fy = 525, range [%s, %s] m, noise sigma %s m." % (
        num(RF["min_range"]), num(RF["max_range"]), num(RF["noise_sigma"])))
    (u0, v0), (u1, v1) = report["fov_footprint"]
    w("  The V-area's table corners project to pixels (%.0f, %.0f) and (%.0f, %.0f); its whole" % (u0, v0, u1, v1))
    w("  box is in the image and in range. The sensor box hangs from the ceiling on a mount;")
    w("  `laser_camera` is the paper's laser-camera device, an obstacle outside the V-area.")
    w("* Clutter: nearest gaps to A (bounding boxes) %s." % ", ".join(
        "%s %s m" % (k, num(round(v, 4))) for k, v in sorted(report["clutter_gaps"].items())))
    w("  Beside A's +y face (over its length) nothing stands within 0.15 m, nor above A.")
    rm = report["reach_margin"]
    w("* Reach (checked by the script): the gripper pointing straight down reaches grasp points")
    w("  0.025 and 0.06 m above a 5 x 5 grid of the V-area, a 3 x 3 grid of the regrasp area and")
    w("  B's groove, with jaws along 0, 45, 90 and 135 deg, each with an IK solution inside the")
    w("  limits whose links and gripper clear every obstacle; the wrist centre reaches 0.25 m")
    w("  above every point of the V-area and of B's groove, with at least %s m to spare" % num(round(rm["margin"], 3)))
    w("  (tightest: %s)." % rm["where"])
    w("")
    w("## Parts A and B, and the task")
    w("")
    w("Part A is a %s m bar with a tongue under it and a chamfer along one top edge (an" % num(A_LENGTH))
    w("extruded 9-sided profile, 11 faces). Parallel face pairs for the gripper: the sides")
    w("(%s m apart), the ends (%s m), top and bottom (%s m). Part B is a block with a groove," % (
        num(round(A_RIGHT - A_LEFT, 6)), num(A_LENGTH), num(A_TOP)))
    w("closed at one end, that A's tongue fits into: the groove is %s m wider and %s m" % (
        num(CLEARANCE), num(CLEARANCE)))
    w("shallower than the tongue, so A, pushed against one wall and the end wall, touches B")
    w("only on the groove floor, that wall and the end wall. B (%s m wide) is wider than A, so" % (
        num(round(B_Y1 - B_Y0, 6))))
    w("at the goal the fingers of a grasp on A's sides must stay above B's top: grip points")
    w("from z = %s m up (A's frame; A's sides end at z = %s) clear B by 5 mm or more, lower" % (
        num(round(SIDE_GRASP_MIN_Z, 6)), num(round(A_TOP - A_CHAMFER, 6))))
    w("ones hit it. The grasp planner's back-projection of B has something to reject, and")
    w("something to keep.")
    w("Both parts' frames are their assembly datum: the")
    w("corner where those three planes meet (A: tongue bottom, tongue's -y side, x = 0 end; B:")
    w("groove floor, groove's y = 0 wall, groove end wall). So the assembled pose of A in B is")
    w("the identity: frame `A_goal` (parent `B`) in the scene, world pose %s." % compact(
        pose_json(B_XYZ, (0.0, 0.0, B_YAW))))
    w("")
    w("Part A faces:")
    w("")
    w(face_table(a))
    w("")
    w("Part B faces:")
    w("")
    w(face_table(b))
    w("")
    w("The task (`tasks/figure1.task.json`), with the paper's Figure 2 labels:")
    w("")
    w("| relation | A face | B face | Figure 2 |")
    w("|---|---|---|---|")
    labels = ["face C of A against face C of B", "face B of A against face B of B",
              "face A of A parallel to face A of B", "fixes the translation along the groove"]
    for (kind, fa, fb, sense), lab in zip(rel, labels):
        w("| %s%s | %d (%s) | %d (%s) | %s |" % (kind, " (%s)" % sense if sense else "",
                                                a.face_index(fa), fa, b.face_index(fb), fb, lab))
    w("")
    w("The first two against relations fix A's rotation and two translations (the parallel")
    w("relation is then implied, as in the paper); the translation along the line where the")
    w("floor and the wall meet stays free, so the fourth relation puts A's end against the")
    w("groove's end wall.")
    w("")
    w("## Other parts (frames at the centre of the bottom)")
    w("")
    w("| mesh | what | faces |")
    w("|---|---|---|")
    w("| `l_bracket.stl` | 50 x 40 mm angle of 8 mm plate, 30 mm wide | %d |" % len(meshes["l_bracket"].faces))
    w("| `wedge.stl` | 60 x 40 mm block, 30 mm high for 20 mm, then a ramp down to 10 mm | %d |" % len(meshes["wedge"].faces))
    w("| `t_block.stl` | T: 60 x 15 mm bar on a 20 x 30 mm stem, 30 mm deep | %d |" % len(meshes["t_block"].faces))
    w("| `hex_prism.stl` | hexagon 40 mm across flats, 50 mm high | %d |" % len(meshes["hex_prism"].faces))
    w("")
    w("## The regrasp workcell (`scenes/regrasp.scene.json`)")
    w("")
    w("The same arm, gripper, table and areas, with the regrasp area only %s m high, and three" % num(REGRASP_AREA_MAX_Z))
    w("box parts to put into fixtures (a plate, role part, with two walls along the block's y")
    w("faces) that take each block lying on its -x face. At the goal only grasps on the block's")
    w("z faces are free, and those are the faces that touch the table (and face up) at the start.")
    w("")
    w("| task | block (x, y, z mm) | what the regrasp planner must find |")
    w("|---|---|---|")
    w("| `tasks/regrasp_block_1.task.json` | 40 x 50 x 45 | one regrasp: held by its x or y faces, put down on a side, picked up by its z faces |")
    w("| `tasks/regrasp_block_2.task.json` | 40 x 65 x 45 | two: `start_wall` keeps the fingers off its y faces at the start and, standing on them, it is too tall for the area, so it goes x -> y (put down flat) -> z (put down on an x face) |")
    w("| `tasks/regrasp_two_steps.task.json` | block_1, then block_3 | two steps, no regrasp: each put on the tray as it lies, 10 cm apart |")
    w("| `tasks/regrasp_block_3.task.json` | 40 x 100 x 45 | none exists: too wide across y for the gripper, and too tall on those faces for the area |")
    w("")
    w("## The planning benchmark (`bench/`)")
    w("")
    w("`bench/suite.json` lists 20 tasks for `handey-cli bench plan`, drawn from a fixed seed and")
    w("checked for overlaps: `figure1_00` to `figure1_11` (the Figure-1 task with A and the clutter")
    w("elsewhere in the V-area, A turned anywhere), `regrasp_00` to `regrasp_05` (block_1 or block_2")
    w("turned, with a clutter box; one or two regrasps), `two_steps_00` and `_01`.")
    w("")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------

# ---------------------------------------------------------------------------------------------
# The regrasp workcell: three blocks to put into fixtures that hold them on their side.

# (name, size x, y, z, start x, y). Each fixture (a plate, role part, with walls along the
# block's y faces) takes its block lying on its -x face: only grasps on the z faces, the ones
# that touch the table at the start, permit the assembly.
# 45 mm high on the table: a grasp halfway up a side (one that can turn about its axis) keeps
# the finger tips 7.5 mm above the table. No two sizes alike: a symmetry of the box would let
# the localizer take it for turned over.
REGRASP_BLOCKS = [("block_1", (0.04, 0.05, 0.045), (0.45, -0.10)),
                  ("block_2", (0.04, 0.065, 0.045), (0.58, -0.05)),
                  ("block_3", (0.04, 0.1, 0.045), (0.50, 0.12))]
REGRASP_FIXTURE_X = [0.25, 0.42, 0.59]
REGRASP_FIXTURE_Y = 0.42
# Low enough that block_2 and block_3 do not fit standing on their y faces.
REGRASP_AREA_MAX_Z = 0.06
REGRASP_TRAY_SIZE = (0.2, 0.12, 0.01)
REGRASP_TRAY_XYZ = (0.3, 0.22, 0.005)


def make_regrasp_scene(bodies, starts=None, extra=(), name="regrasp"):
    """starts: {block name: (x, y, yaw)} overriding REGRASP_BLOCKS; extra: more bodies."""
    def box(name, role, size, xyz, color):
        return {"name": name, "role": role, "shape": {"box": [round(float(c), 6) for c in size]},
                "pose": pose_json([round(float(c), 6) for c in xyz], (0.0, 0.0, 0.0)), "color": color}

    out = []
    for b in bodies:
        if b["name"] in ("table", "pedestal", "ceiling"):
            out.append({"name": b["name"], "role": b["role"], "shape": {"box": [float(c) for c in b["shape"]["box"]]},
                        "pose": pose_json(*b["pose"]), "color": b["color"]})
    starts = starts or {}
    for (block, (sx, sy, sz), (x, y)), fx in zip(REGRASP_BLOCKS, REGRASP_FIXTURE_X):
        k = block[-1]
        check(sx < REGRASP_AREA_MAX_Z and sz < REGRASP_AREA_MAX_Z, "%s must fit lying down" % block)
        x, y, yaw = starts.get(block, (x, y, 0.0))
        b = box(block, "part", (sx, sy, sz), (x, y, sz / 2), [0.85, 0.35, 0.2])
        b["pose"] = pose_json([round(x, 6), round(y, 6), sz / 2], (0.0, 0.0, round(yaw, 6)))
        out.append(b)
        out.append(box("fixture_" + k, "part", (0.12, sy + 0.05, 0.02), (fx, REGRASP_FIXTURE_Y, 0.01),
                       [0.25, 0.55, 0.3]))
        for sign, side in ((1, "a"), (-1, "b")):
            out.append(box("fixture_%s_wall_%s" % (k, side), "obstacle", (0.12, 0.01, sx + 0.005),
                           (fx, REGRASP_FIXTURE_Y + sign * (sy / 2 + 0.001 + 0.005), 0.02 + (sx + 0.005) / 2),
                           [0.3, 0.45, 0.3]))
    # A tray for the two-step task: both blocks are put on it as they lie.
    out.append(box("tray", "part", REGRASP_TRAY_SIZE, REGRASP_TRAY_XYZ, [0.55, 0.55, 0.6]))
    # A wall beside block_2 at the start (along its +y face, turning with it): no finger fits
    # between them.
    (_, (_, sy2, _), (x2, y2)) = REGRASP_BLOCKS[1]
    x2, y2, yaw2 = starts.get("block_2", (x2, y2, 0.0))
    d = sy2 / 2 + 0.004 + 0.005
    wall = box("start_wall", "obstacle", (0.1, 0.01, 0.06), (0, 0, 0.03), [0.45, 0.45, 0.48])
    wall["pose"] = pose_json([round(x2 - math.sin(yaw2) * d, 6), round(y2 + math.cos(yaw2) * d, 6), 0.03],
                             (0.0, 0.0, round(yaw2, 6)))
    out.append(wall)
    out.extend(extra)
    scene = {
        "format": "handey-scene/1",
        "name": name,
        **workcell_fields(),
        "regrasp_area": {"min": list(REGRASP_MIN), "max": [REGRASP_MAX[0], REGRASP_MAX[1], REGRASP_AREA_MAX_Z]},
        "frames": [],
        "bodies": out,
    }
    return to_json_scene(scene)


def make_regrasp_tasks():
    tasks = {}
    for (name, (sx, sy, sz), _), k in zip(REGRASP_BLOCKS, "123"):
        relations = [
            {"type": "against", "a": {"point": [-sx / 2, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]},
             "b": {"point": [0.0, 0.0, 0.01], "normal": [0.0, 0.0, 1.0]}},
            {"type": "parallel", "a": {"point": [0.0, 0.0, sz / 2], "normal": [0.0, 0.0, 1.0]},
             "b": {"point": [-0.06, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]}, "sense": "same"}]
        lines = ['{', '  "format": "handey-task/1",', '  "name": "put %s into fixture_%s",' % (name, k),
                 '  "steps": [', '    {', '      "place": "%s",' % name, '      "on": "fixture_%s",' % k,
                 '      "relations": [']
        lines.append(",\n".join("        " + compact(r) for r in relations))
        lines += ['      ],',
                  '      "reference": %s' % compact(pose_json((0.0, 0.0, 0.01 + sx / 2), (0.0, -math.pi / 2, 0.0))),
                  '    }', '  ]', '}']
        tasks["tasks/regrasp_%s.task.json" % name] = "\n".join(lines) + "\n"
    # Two steps: block_1, then block_3, put on the tray as they lie (bottom on its top), their
    # centres 10 cm apart along it.
    steps = []
    for (name, (sx, sy, sz), _), dx in ((REGRASP_BLOCKS[0], -0.05), (REGRASP_BLOCKS[2], 0.05)):
        top = REGRASP_TRAY_SIZE[2] / 2
        rel = [{"type": "against", "a": {"point": [0.0, 0.0, -sz / 2], "normal": [0.0, 0.0, -1.0]},
                "b": {"point": [0.0, 0.0, top], "normal": [0.0, 0.0, 1.0]}},
               {"type": "parallel", "a": {"point": [sx / 2, 0.0, 0.0], "normal": [1.0, 0.0, 0.0]},
                "b": {"point": [0.1, 0.0, 0.0], "normal": [1.0, 0.0, 0.0]}, "sense": "same"}]
        steps.append('    {\n      "place": "%s",\n      "on": "tray",\n      "relations": [\n%s\n      ],\n'
                     '      "reference": %s\n    }' % (
                         name, ",\n".join("        " + compact(r) for r in rel),
                         compact(pose_json((dx, 0.0, top + sz / 2), (0.0, 0.0, 0.0)))))
    tasks["tasks/regrasp_two_steps.task.json"] = (
        '{\n  "format": "handey-task/1",\n  "name": "block_1 then block_3 onto the tray",\n'
        '  "steps": [\n' + ",\n".join(steps) + '\n  ]\n}\n')
    return tasks


# ---------------------------------------------------------------------------------------------
# The planning benchmark (`handey-cli bench plan`): the Figure-1 task with A and the clutter
# elsewhere in the V-area, the regrasp tasks with the blocks turned and clutter beside them, and
# the two-step task. Poses drawn from a fixed seed; every layout is checked for overlaps.

BENCH_SEED = 20261215


def footprint_apart(a, b, gap):
    """Discs of radius r at (x, y): apart by gap."""
    (ax, ay, ar), (bx, by, br) = a, b
    return math.hypot(ax - bx, ay - by) >= ar + br + gap


def draw_layout(rng, discs, fixed, tries=2000):
    """Centres for the discs (name, radius) inside the V-area, apart from one another and from
    the fixed discs."""
    for _ in range(tries):
        placed = []
        ok = True
        for name, r in discs:
            x = rng.uniform(V_MIN[0] + r + 0.01, V_MAX[0] - r - 0.01)
            y = rng.uniform(V_MIN[1] + r + 0.01, V_MAX[1] - r - 0.01)
            d = (x, y, r)
            if not all(footprint_apart(d, f, 0.03) for f in fixed + [p[1] for p in placed]):
                ok = False
                break
            placed.append((name, d))
        if ok:
            return dict((n, (x, y)) for n, (x, y, r) in placed)
    raise GenError("no layout found for %r" % [n for n, _ in discs])


def make_bench(bodies):
    import random
    rng = random.Random(BENCH_SEED)
    files, entries = {}, []
    a_radius = math.hypot(A_LENGTH, A_RIGHT - A_LEFT) / 2
    for n in range(12):
        yaw = round(rng.uniform(-math.pi, math.pi), 4)
        spots = draw_layout(rng, [("A", a_radius), ("clutter_1", 0.035), ("clutter_2", 0.05),
                                  ("clutter_3", 0.03)], [])
        varied = []
        for b in bodies:
            b = dict(b)
            if b["name"] == "A":
                b["pose"] = (part_pose_from_center(A_CENTER_LOCAL, spots["A"], yaw), (0.0, 0.0, yaw))
            elif b["name"] in spots:
                (xyz, rpy) = b["pose"]
                b["pose"] = ((round(spots[b["name"]][0], 6), round(spots[b["name"]][1], 6), xyz[2]),
                             (0.0, 0.0, round(rng.uniform(-math.pi, math.pi), 4)))
            varied.append(b)
        name = "figure1_%02d" % n
        files["bench/%s.scene.json" % name] = make_scene(varied, "bench_" + name)
        entries.append({"name": name, "scene": name + ".scene.json",
                        "task": "../tasks/figure1.task.json", "regrasps": 0})
    # The regrasp tasks: block_1 (one regrasp) or block_2 (two), turned, with a clutter box.
    others = {"block_1": [("block_2", 0.045), ("block_3", 0.055)],
              "block_2": [("block_1", 0.035), ("block_3", 0.055)]}
    for n in range(6):
        block = "block_1" if n % 2 == 0 else "block_2"
        radius = 0.035 if block == "block_1" else 0.05  # block_2 with its wall
        spots = draw_layout(rng, [(block, radius), ("box", 0.03)] + others[block], [])
        starts = {}
        for b, _ in [(block, radius)] + others[block]:
            starts[b] = (spots[b][0], spots[b][1], round(rng.uniform(-math.pi / 2, math.pi / 2), 4))
        clutter = {"name": "clutter_box", "role": "clutter", "shape": {"box": [0.04, 0.04, 0.06]},
                   "pose": pose_json([round(spots["box"][0], 6), round(spots["box"][1], 6), 0.03],
                                     (0.0, 0.0, round(rng.uniform(-math.pi, math.pi), 4))),
                   "color": [0.6, 0.6, 0.25]}
        name = "regrasp_%02d" % n
        files["bench/%s.scene.json" % name] = make_regrasp_scene(bodies, starts, [clutter], "bench_" + name)
        entries.append({"name": name, "scene": name + ".scene.json",
                        "task": "../tasks/regrasp_%s.task.json" % block,
                        "regrasps": 1 if block == "block_1" else 2})
    for n in range(2):
        spots = draw_layout(rng, [("block_1", 0.035), ("block_3", 0.055), ("block_2", 0.05)], [])
        starts = dict((b, (spots[b][0], spots[b][1], round(rng.uniform(-0.5, 0.5), 4))) for b in spots)
        name = "two_steps_%02d" % n
        files["bench/%s.scene.json" % name] = make_regrasp_scene(bodies, starts, [], "bench_" + name)
        entries.append({"name": name, "scene": name + ".scene.json",
                        "task": "../tasks/regrasp_two_steps.task.json", "regrasps": 0})
    lines = ['{', '  "format": "handey-bench-suite/1",', '  "tasks": [']
    lines.append(",\n".join("    " + compact(e) for e in entries))
    lines += ['  ]', '}']
    files["bench/suite.json"] = "\n".join(lines) + "\n"
    return files


def generate():
    meshes = {}
    for make, min_faces in ((make_part_a, 8), (make_part_b, 8), (make_l_bracket, 8),
                            (make_wedge, 7), (make_t_block, 10), (make_hex_prism, 8)):
        m = make()
        finish_mesh(m, min_faces)
        meshes[m.name] = m
    a = meshes["part_a"]
    check(len(a.faces) >= 8, "A needs 8 faces")
    bodies = make_bodies()
    report = {}
    run_checks(meshes, bodies, report)
    files = {}
    for name, m in meshes.items():
        files["parts/%s.stl" % name] = m.stl()
    files["robots/puma560/puma560.urdf"] = make_urdf()
    files["scenes/figure1.scene.json"] = make_scene(bodies)
    by_index, by_point, rel = make_tasks(meshes)
    files["tasks/figure1.task.json"] = by_index
    files["tasks/figure1_points.task.json"] = by_point
    files["scenes/regrasp.scene.json"] = make_regrasp_scene(bodies)
    files.update(make_regrasp_tasks())
    files.update(make_bench(bodies))
    files["README.md"] = make_readme(meshes, bodies, rel, report)
    return files


def main(argv):
    check_only = "--check" in argv[1:]
    try:
        files = generate()
    except GenError as e:
        sys.stderr.write("gen_models.py: %s\n" % e)
        return 2
    stale = []
    for rel_path in sorted(files):
        path = os.path.join(MODELS, rel_path)
        old = None
        if os.path.exists(path):
            with open(path, "r", encoding="utf-8") as f:
                old = f.read()
        if old == files[rel_path]:
            continue
        stale.append(rel_path)
        if not check_only:
            os.makedirs(os.path.dirname(path), exist_ok=True)
            tmp = path + ".tmp.gen"
            with open(tmp, "w", encoding="utf-8", newline="\n") as f:
                f.write(files[rel_path])
            os.replace(tmp, path)
    if check_only:
        for p in stale:
            sys.stderr.write("out of date: models/%s\n" % p)
        return 1 if stale else 0
    sys.stderr.write("gen_models.py: %d files, %d rewritten\n" % (len(files), len(stale)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

"""The site description (site.json): the floor and each receiver's pose in the world frame.

    {"name": "lab", "floor_mm": [[0, 0], [4000, 4000]],
     "default_sigma_mm": 3.0,
     "receivers": [{"id": "r1", "R": [[...], [...], [...]], "t": [x, y, z],
                    "footprint": [[x, y], ...]}, ...]}

World = R @ receiver + t (mm); a receiver's frame has its origin at the lens centre and Z along
the optical axis (docs/architecture.md), so a receiver on the ceiling looking straight down at
yaw psi has R = Rz(psi) @ diag(1, -1, -1) (`pose_down`). `footprint` (optional) is the floor
polygon, in world mm, where the receiver's positions count: the fusion ignores (and counts as
`outside_footprint`) a position outside it — at the edge of the field of view a window holds a
spot partly off the sensor or an agent entering or leaving the view, and a neighbour sees the
agent better there — and the live view draws it. Errors name the key and the problem.
"""

import json
import math
import re

import numpy as np

ID_RE = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


class SiteError(ValueError):
    pass


def pose_down(x_mm, y_mm, height_mm, yaw_deg=0.0):
    """(R, t) of a receiver at (x, y, height) looking straight down, rotated by yaw about Z."""
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return rz @ np.diag([1.0, -1.0, -1.0]), np.array([x_mm, y_mm, height_mm], float)


def in_polygon(poly, x, y):
    """(x, y) inside the polygon [[x, y], ...] (even-odd rule; the compiled fusion computes
    the same expressions)."""
    inside = False
    n = len(poly)
    for i in range(n):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n]
        if (y1 > y) != (y2 > y) and x < (x2 - x1) * (y - y1) / (y2 - y1) + x1:
            inside = not inside
    return inside


class Receiver:
    def __init__(self, rid, R, t, footprint=None):
        self.id = rid
        self.R = np.asarray(R, float)
        self.t = np.asarray(t, float)
        self.footprint = footprint
        # plain floats for the per-message transform (faster than numpy on 3-vectors)
        self.r = [[float(v) for v in row] for row in self.R]
        self.tt = [float(v) for v in self.t]

    def to_world(self, p):
        r, t = self.r, self.tt
        return (r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2] + t[0],
                r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2] + t[1],
                r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2] + t[2])

    def cov_to_world_xy(self, c6):
        """Receiver-frame covariance [xx, xy, xz, yy, yz, zz] -> world (xx, xy, yy): rows 0 and
        1 of R C R^T, written out (the per-position cost of the fusion)."""
        cxx, cxy, cxz, cyy, cyz, czz = c6
        (a0, a1, a2), (b0, b1, b2) = self.r[0], self.r[1]
        # u = C a, w = C b
        u0 = cxx * a0 + cxy * a1 + cxz * a2
        u1 = cxy * a0 + cyy * a1 + cyz * a2
        u2 = cxz * a0 + cyz * a1 + czz * a2
        w0 = cxx * b0 + cxy * b1 + cxz * b2
        w1 = cxy * b0 + cyy * b1 + cyz * b2
        w2 = cxz * b0 + cyz * b1 + czz * b2
        return (a0 * u0 + a1 * u1 + a2 * u2, b0 * u0 + b1 * u1 + b2 * u2,
                b0 * w0 + b1 * w1 + b2 * w2)

    def to_json(self):
        d = {"id": self.id, "R": self.R.tolist(), "t": self.t.tolist()}
        if self.footprint is not None:
            d["footprint"] = self.footprint
        return d


class Site:
    def __init__(self, receivers, floor_mm=((0.0, 0.0), (4000.0, 4000.0)), name="site",
                 default_sigma_mm=3.0):
        self.receivers = {r.id: r for r in receivers}
        self.floor_mm = [list(map(float, floor_mm[0])), list(map(float, floor_mm[1]))]
        self.name = name
        self.default_sigma_mm = float(default_sigma_mm)

    def to_json(self):
        return {"name": self.name, "floor_mm": self.floor_mm,
                "default_sigma_mm": self.default_sigma_mm,
                "receivers": [r.to_json() for r in self.receivers.values()]}

    def save(self, path):
        with open(path, "w") as f:
            json.dump(self.to_json(), f, indent=1)


def _num(v, where):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SiteError(f"{where} must be a finite number")
    return float(v)


def parse(doc, name="site.json"):
    if not isinstance(doc, dict):
        raise SiteError(f"{name}: top level must be an object")
    known = {"name", "floor_mm", "default_sigma_mm", "receivers"}
    for k in doc:
        if k not in known:
            raise SiteError(f"{name}: unknown key \"{k}\"")
    rx = doc.get("receivers")
    if not isinstance(rx, list) or not rx:
        raise SiteError(f"{name}: \"receivers\" must be a non-empty array")
    out = []
    for i, r in enumerate(rx):
        w = f"{name}: receivers[{i}]"
        if not isinstance(r, dict):
            raise SiteError(f"{w} must be an object")
        for k in r:
            if k not in ("id", "R", "t", "footprint"):
                raise SiteError(f"{w}: unknown key \"{k}\"")
        rid = r.get("id")
        if not isinstance(rid, str) or not ID_RE.match(rid):
            raise SiteError(f"{w}.id must be 1 .. 64 of [A-Za-z0-9_.-]")
        if any(o.id == rid for o in out):
            raise SiteError(f"{w}.id \"{rid}\" appears twice")
        R = r.get("R")
        if not isinstance(R, list) or len(R) != 3 or any(not isinstance(row, list) or len(row) != 3
                                                         for row in R):
            raise SiteError(f"{w}.R must be a 3 x 3 array")
        R = np.array([[_num(v, f"{w}.R") for v in row] for row in R])
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
            raise SiteError(f"{w}.R must be a rotation (orthonormal, det +1)")
        t = r.get("t")
        if not isinstance(t, list) or len(t) != 3:
            raise SiteError(f"{w}.t must be an array of 3 numbers")
        t = [_num(v, f"{w}.t") for v in t]
        fp = r.get("footprint")
        if fp is not None:
            if not isinstance(fp, list) or len(fp) < 3 or any(
                    not isinstance(p, list) or len(p) != 2 for p in fp):
                raise SiteError(f"{w}.footprint must be an array of >= 3 [x, y] points")
            fp = [[_num(v, f"{w}.footprint") for v in p] for p in fp]
        out.append(Receiver(rid, R, t, fp))
    floor = doc.get("floor_mm", [[0, 0], [4000, 4000]])
    try:
        floor = [[_num(v, f"{name}: floor_mm") for v in p] for p in floor]
        assert len(floor) == 2 and all(len(p) == 2 for p in floor)
    except (TypeError, AssertionError):
        raise SiteError(f"{name}: floor_mm must be [[x0, y0], [x1, y1]]")
    sig = _num(doc.get("default_sigma_mm", 3.0), f"{name}: default_sigma_mm")
    if sig <= 0:
        raise SiteError(f"{name}: default_sigma_mm must be positive")
    return Site(out, floor, str(doc.get("name", "site")), sig)


def load(path):
    try:
        with open(path) as f:
            doc = json.load(f)
    except OSError as e:
        raise SiteError(f"{path}: cannot read: {e.strerror}")
    except json.JSONDecodeError as e:
        raise SiteError(f"{path}: invalid JSON at line {e.lineno} column {e.colno}: {e.msg}")
    return parse(doc, path)

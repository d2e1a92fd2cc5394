"""The engine: a Simulation owns the disc, segment and body state and steps it.

Model (law, gravity, thickness, dt, domain) is fixed at construction; the state lives in packed
Taichi ndarrays (layout in :mod:`taichi_dem.layout`), allocated when the first step (or query) needs
them.  Two state buffers are used in turn: a substep reads one and writes the other.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
import zipfile

import numpy as np

from . import layout as L
from .bodies import Body, BodyRecord, Wall
from .params import LinearSpringDashpot
from .runtime import current, real_dtype

HEX_DENSITY = math.pi / (2.0 * math.sqrt(3.0))      # densest packing of equal discs in the plane
Z_MAX = 6                                           # contacts per disc in a dense 2-D packing
FORMAT_VERSION = 2          # 2: wall-contact table apart from the per-disc history rows
_NO_POSE = (-1, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0)   # a substep launch's "no body to place"


_K = None


def _kernels():
    """The kernels module, imported on first use (it needs Taichi started)."""
    global _K
    if _K is None:
        from . import kernels
        _K = kernels
    return _K


class DEMError(RuntimeError):
    """A guard rail tripped: overlap beyond the bound, non-finite state, a disc leaving the domain,
    or a capacity overflow.  The message names what and where."""


def _as_real_array(name, value, shape_tail, n=None):
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got {type(value).__name__}") from None
    if shape_tail == (2,) and a.ndim == 1 and a.size == 2 and n in (None, 1):
        a = a.reshape(1, 2)
    if a.ndim == 0 and n is not None and shape_tail == ():
        a = np.full(n, float(a))
    want = ((n,) if n is not None else (a.shape[0] if a.ndim else 0,)) + shape_tail
    if a.shape != want:
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = int(np.argwhere(~np.isfinite(a.reshape(a.shape[0], -1)))[0, 0])
        raise ValueError(f"{name}[{bad}] is not finite")
    return a


_LAUNCHERS = None


def _launchers():
    """(substep, substep4) through the lean launch path (taichi_dem.launch), made once per process."""
    global _LAUNCHERS
    if _LAUNCHERS is None:
        from . import kernels as K
        from .launch import Launcher

        _LAUNCHERS = (Launcher(K.substep), Launcher(K.substep4))
    return _LAUNCHERS


def _narrow_saved_rows(data, hw: int) -> int:
    """Cut saved neighbour and history rows (width data["maxn"]) to the slots their discs use, or
    NBR_AUTO_START if more; returns the width.  (Rows grow again when needed: a save's rows may be
    wider than its discs need now, e.g. a bed cached before rows grew on demand.)"""
    maxn = int(data["maxn"])
    nbr = data["nbr"]
    need = max(L.NBR_AUTO_START, int(nbr[:, 0].max()) if nbr.shape[0] else 0)
    if need >= maxn:
        return maxn
    cut = np.empty((nbr.shape[0], need + 2), dtype=nbr.dtype)
    cut[:, :need + 1] = nbr[:, :need + 1]
    cut[:, need + 1] = nbr[:, maxn + 1]                 # the wall slot ends the row
    data["nbr"] = cut
    data["hist"] = np.ascontiguousarray(data["hist"][:, :hw * need])
    return need


class _LazyArrays(dict):
    """The arrays of an open .npz, each read from the file on first access; ``pop`` hands one over
    without keeping it, so a load holds at most one saved array besides the engine's."""

    def __init__(self, z):
        super().__init__()
        self._z, self._keys = z, set(z.files)

    def __missing__(self, key):
        if key not in self._keys:
            raise KeyError(key)
        value = self[key] = self._z[key]
        return value

    def pop(self, key, *default):
        if dict.__contains__(self, key):
            self._keys.discard(key)
            return dict.pop(self, key)
        if key in self._keys:
            self._keys.discard(key)
            return self._z[key]
        if default:
            return default[0]
        raise KeyError(key)

    def get(self, key, default=None):
        try:
            return self[key]
        except KeyError:
            return default


def _upgrade_v1(data: dict, meta: dict) -> None:
    """Rewrite, in place, the contact arrays of a format-1 save (segment slots and sqrt(m_eff)
    inside every disc's rows) into the format-2 layout (per-disc rows of springs only, a wall
    table for the discs near segments).  Exact: no value is recomputed."""
    maxn, maxs = int(meta["maxn"]), int(meta["maxs"])
    law, wall = meta["config"]["law"], meta["config"]["wall_law"]
    hw = L.hist_width(law.get("rolling_friction", 0.0) > 0 or wall.get("rolling_friction", 0.0) > 0)
    nbr, hist = data["nbr"], data["hist"]
    n = nbr.shape[0]
    near = np.nonzero(nbr[:, maxn + 1] > 0)[0]          # discs with segments, in disc order
    new_nbr = np.zeros((n, maxn + 2), dtype=np.int32)
    new_nbr[:, :maxn + 1] = nbr[:, :maxn + 1]
    new_nbr[:, maxn + 1] = -1
    new_nbr[near, maxn + 1] = np.arange(near.size)
    data["nbr"] = new_nbr
    data["hist"] = np.ascontiguousarray(hist[:, :3 * maxn].reshape(n, maxn, 3)[:, :, :hw].reshape(n, hw * maxn))
    rows = max(near.size, 1)
    wnbr = np.zeros((rows, maxs + 1), dtype=np.int32)
    whist = np.zeros((rows, L.HS_W * maxs))
    wnbr[:near.size] = nbr[near, maxn + 1:maxn + 2 + maxs]
    whist[:near.size] = hist[near, 3 * maxn:3 * maxn + L.HS_W * maxs]
    data["wnbr"], data["whist"] = wnbr, whist
    meta["config"]["format_version"] = FORMAT_VERSION


class Simulation:
    """A 2-D disc DEM simulation (see the package docstring for the API)."""

    def __init__(self, law: LinearSpringDashpot, gravity=(0.0, -9.81), thickness_m: float = 1.0,
                 dt: float | None = None, *, wall_law: LinearSpringDashpot | None = None,
                 domain=None, dt_fraction: float = 1.0 / 25.0, skin: float | None = None,
                 max_overlap_fraction: float = 0.25, max_neighbours: int | None = None,
                 max_segments_per_disc: int = 6, cell_capacity: int | None = None,
                 track_energy: bool = False, background_damping_per_s: float = 0.0):
        if current() is None:
            raise RuntimeError("call taichi_dem.init(arch, precision) before building a Simulation")
        if not isinstance(law, LinearSpringDashpot):
            raise ValueError(f"law must be a taichi_dem.LinearSpringDashpot, got {type(law).__name__}")
        if wall_law is not None and not isinstance(wall_law, LinearSpringDashpot):
            raise ValueError("wall_law must be a taichi_dem.LinearSpringDashpot or None")
        g = np.asarray(gravity, dtype=np.float64)
        if g.shape != (2,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity must be two finite numbers (m/s^2), got {gravity!r}")
        if not (math.isfinite(thickness_m) and thickness_m > 0):
            raise ValueError(f"thickness_m={thickness_m!r} must be > 0 (m)")
        if dt is not None and not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt={dt!r} must be > 0 (s) or None for automatic")
        if not (0.0 < dt_fraction <= 0.25):
            raise ValueError(f"dt_fraction={dt_fraction!r} must be in (0, 0.25]")
        if skin is not None and not (math.isfinite(skin) and skin > 0):
            raise ValueError(f"skin={skin!r} must be > 0 (m) or None for 0.25 x largest radius")
        if not (0.0 < max_overlap_fraction < 1.0):
            raise ValueError(f"max_overlap_fraction={max_overlap_fraction!r} must be in (0, 1)")
        if not (int(max_segments_per_disc) >= 1):
            raise ValueError("max_segments_per_disc must be >= 1")
        self.law = law
        self.wall_law = wall_law if wall_law is not None else law
        self.gravity = (float(g[0]), float(g[1]))
        self.thickness_m = float(thickness_m)
        self._dt_user = None if dt is None else float(dt)
        self.dt_fraction = float(dt_fraction)
        self._skin_user = skin
        self.max_overlap_fraction = float(max_overlap_fraction)
        self._maxn_user = max_neighbours
        self.max_segments_per_disc = int(max_segments_per_disc)
        self._cellcap_user = cell_capacity
        self.track_energy = bool(track_energy)
        self._damp = 0.0
        self.background_damping_per_s = background_damping_per_s
        self._domain_user = None
        if domain is not None:
            d = np.asarray(domain, dtype=np.float64)
            if d.shape != (2, 2) or not np.all(np.isfinite(d)) or np.any(d[1] <= d[0]):
                raise ValueError(f"domain must be ((xmin, ymin), (xmax, ymax)) with max > min, got {domain!r}")
            self._domain_user = d
        # discs (host copies until the arrays are built)
        self._x = np.zeros((0, 2))
        self._v = np.zeros((0, 2))
        self._w = np.zeros(0)
        self._r = np.zeros(0)
        self._rho = np.zeros(0)
        # segments and bodies
        self._seg_local = np.zeros((0, 4))
        self._seg_int = np.zeros((0, 4), dtype=np.int64)   # body, tag, owns_a, owns_b
        self._bodies: list[BodyRecord] = []
        self._tags: list[tuple[int, object]] = []
        self._handles = []
        # run state
        self._built = False
        self._geo_dirty = True
        self._steps = 0
        self._t0 = 0.0
        self._wrench_buf = None
        self._body_disp = 0.0           # largest body displacement since the wall table was listed, m
        self._pending_pose = None       # (body, x, y, cos, sin, vx, vy, omega) for the next launch
        self.rebuilds = 0               # full neighbour-list rebuilds
        self.wall_rebuilds = 0          # wall-table-only rebuilds (a body moved, the discs did not)
        self.neighbour_row_growths = 0  # times the neighbour rows were widened (max_neighbours=None)

    # ------------------------------------------------------------------ building the scene
    def add_discs(self, x, radius, density, v=None, omega=None) -> np.ndarray:
        """Add discs at centres x (N, 2) [m] with radius (N,) [m], density (N,) or scalar [kg/m^3],
        optional velocity v (N, 2) [m/s] and spin omega (N,) [rad/s].  Returns their indices."""
        if self._built:
            raise RuntimeError("add_discs must come before the first step or query of the state")
        x = _as_real_array("x", x, (2,))
        n = x.shape[0]
        r = _as_real_array("radius", radius, (), n)
        rho = _as_real_array("density", density, (), n)
        if np.any(r <= 0):
            k = int(np.argmax(r <= 0))
            raise ValueError(f"radius[{k}]={float(r[k])!r} must be > 0 (m)")
        if np.any(rho <= 0):
            k = int(np.argmax(rho <= 0))
            raise ValueError(f"density[{k}]={float(rho[k])!r} must be > 0 (kg/m^3)")
        v = np.zeros((n, 2)) if v is None else _as_real_array("v", v, (2,), n)
        w = np.zeros(n) if omega is None else _as_real_array("omega", omega, (), n)
        start = self._x.shape[0]
        self._x = np.vstack([self._x, x])
        self._v = np.vstack([self._v, v])
        self._w = np.concatenate([self._w, w])
        self._r = np.concatenate([self._r, r])
        self._rho = np.concatenate([self._rho, rho])
        return np.arange(start, start + n)

    def _new_tag(self, body_index, name):
        self._tags.append((body_index, name))
        return len(self._tags) - 1

    def add_segment(self, a, b) -> Wall:
        """A static wall from a=(x0, y0) to b=(x1, y1) [m]."""
        a = _as_real_array("a", a, (2,), 1)[0]
        b = _as_real_array("b", b, (2,), 1)[0]
        if np.allclose(a, b, rtol=0, atol=0):
            raise ValueError("add_segment: the two end points coincide")
        bi = len(self._bodies)
        tag = self._new_tag(bi, "wall")
        s0 = self._seg_local.shape[0]
        self._seg_local = np.vstack([self._seg_local, np.r_[a, b][None]])
        self._seg_int = np.vstack([self._seg_int, [[bi, tag, 1, 1]]])
        rec = BodyRecord(bi, s0, s0 + 1, ("wall",), (tag,), 0.0, True)
        self._bodies.append(rec)
        self._geo_dirty = True
        h = Wall(self, rec)
        self._handles.append(h)
        return h

    def add_body(self, vertices, segments=None, tags=None) -> Body:
        """A kinematic polygon: vertices (V, 2) [m] in the body frame, segments (S, 2) vertex index
        pairs (default: the closed polygon), tags (S,) labels (default all "body").  At a vertex
        shared by several segments one segment owns the end point, so a disc touching a convex
        corner feels one contact, not two."""
        vert = _as_real_array("vertices", vertices, (2,))
        nv = vert.shape[0]
        if nv < 2:
            raise ValueError("vertices needs at least 2 points")
        if segments is None:
            segments = [(k, (k + 1) % nv) for k in range(nv)] if nv > 2 else [(0, 1)]
        seg = np.asarray(segments, dtype=np.int64)
        if seg.ndim != 2 or seg.shape[1] != 2 or seg.shape[0] < 1:
            raise ValueError(f"segments must have shape (S, 2), got {seg.shape}")
        if seg.min() < 0 or seg.max() >= nv:
            raise ValueError(f"segments index vertices 0..{nv - 1}; got range {seg.min()}..{seg.max()}")
        if np.any(seg[:, 0] == seg[:, 1]):
            raise ValueError("a segment joins a vertex to itself")
        ns = seg.shape[0]
        if tags is None:
            tags = ["body"] * ns
        tags = list(tags)
        if len(tags) != ns:
            raise ValueError(f"tags must have one entry per segment ({ns}), got {len(tags)}")
        bi = len(self._bodies)
        names = tuple(dict.fromkeys(tags))
        ids = tuple(self._new_tag(bi, nm) for nm in names)
        owner: dict[int, int] = {}
        rows = []
        for k, (va, vb) in enumerate(seg):
            oa = owner.setdefault(int(va), k) == k
            ob = owner.setdefault(int(vb), k) == k
            rows.append([bi, ids[names.index(tags[k])], int(oa), int(ob)])
        s0 = self._seg_local.shape[0]
        self._seg_local = np.vstack([self._seg_local, np.c_[vert[seg[:, 0]], vert[seg[:, 1]]]])
        self._seg_int = np.vstack([self._seg_int, np.asarray(rows, dtype=np.int64)])
        rad = float(np.max(np.hypot(vert[:, 0], vert[:, 1])))
        rec = BodyRecord(bi, s0, s0 + ns, names, ids, rad, False)
        self._bodies.append(rec)
        self._geo_dirty = True
        h = Body(self, rec)
        self._handles.append(h)
        return h

    @property
    def background_damping_per_s(self) -> float:
        """gamma [1/s] of a drag force -gamma m v (and torque -gamma I omega) on every disc: zero for
        physics, set while preparing a bed to damp the slow collective modes of a deep bed that the
        contact dashpots barely touch (the 'global damping' of bed preparation, e.g. LAMMPS's
        fix viscous); its work counts as dissipated."""
        return self._damp

    @background_damping_per_s.setter
    def background_damping_per_s(self, value: float) -> None:
        v = float(value)
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"background_damping_per_s={value!r} must be >= 0 (1/s)")
        if v != self._damp:
            self._damp = v
            self._geo_dirty = True

    # ------------------------------------------------------------------ derived model quantities
    @property
    def n_discs(self) -> int:
        return int(self._x.shape[0]) if not self._built else self._n

    def _mass(self):
        return self._rho * math.pi * self._r ** 2 * self.thickness_m       # m = rho pi r^2 t, kg

    def contact_time(self) -> float:
        """Duration [s] of the stiffest binary contact: the lightest pair of discs (m_eff = m/2) or
        the lightest disc on a segment (m_eff = m), with the stiffest mode: normal k_n or tangential
        3 k_t (a disc's rotation adds r^2/I = 2/m to 1/m, so the tangential mode sees 3 k_t / m_eff).
        t_c = pi / (omega_0 sqrt(1 - zeta^2)) (Schwager & Poeschel 2008, Eq. 7)."""
        if self._r.size == 0:
            raise RuntimeError("add discs before asking for the time step")
        m_min = float(np.min(self._mass()))
        tc = math.inf
        for law, meff in ((self.law, 0.5 * m_min), (self.wall_law, m_min)):
            k = max(law.k_n, 3.0 * law.k_t)
            z = law.damping_ratio
            tc = min(tc, math.pi / (math.sqrt(k / meff) * math.sqrt(1.0 - z * z)))
        return tc

    def stable_dt(self) -> float:
        """Largest dt accepted [s]: symplectic Euler is stable for omega dt < 2 (linear oscillator);
        a disc with Z contacts raises the largest frequency by at most sqrt(Z) (Gershgorin bound on
        the stiffness matrix), Z = 6 in 2-D: dt_max = 2 / (sqrt(6) omega) ~ 0.26 t_c."""
        tc = self.contact_time()
        omega = math.pi / tc
        return 2.0 / (math.sqrt(Z_MAX) * omega)

    @property
    def dt(self) -> float:
        """The time step [s]: the configured one, or dt_fraction x the stiffest contact time."""
        if self._dt_user is None:
            return self.dt_fraction * self.contact_time()
        bound = self.stable_dt()
        if self._dt_user > bound:
            raise ValueError(f"dt={self._dt_user:.4g} s exceeds the stable bound {bound:.4g} s "
                             f"(contact time {self.contact_time():.4g} s); use dt <= {bound:.4g} or dt=None")
        return self._dt_user

    @property
    def skin(self) -> float:
        if self._skin_user is not None:
            return float(self._skin_user)
        return 0.25 * float(np.max(self._r))

    @property
    def time(self) -> float:
        return self._t0 + self._steps * self._dt_cached if self._built else self._t0

    @property
    def steps_taken(self) -> int:
        return self._steps

    # ------------------------------------------------------------------ allocation
    def _domain(self):
        if self._domain_user is not None:
            return self._domain_user
        pts = [self._x]
        if self._seg_local.shape[0]:
            w = self._segments_world()
            pts += [w[:, :2], w[:, 2:]]
        allp = np.vstack(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        margin = 0.25 * (hi - lo) + 8.0 * float(np.max(self._r))
        return np.array([lo - margin, hi + margin])

    def _segments_world(self):
        out = self._seg_local.copy()
        for rec in self._bodies:
            if rec.static:
                continue
            x, y, a = rec.pose[0], rec.pose[1], rec.pose[2]
            c, s = math.cos(a), math.sin(a)
            sl = self._seg_local[rec.seg_start:rec.seg_stop]
            for e in (0, 2):
                out[rec.seg_start:rec.seg_stop, e] = c * sl[:, e] - s * sl[:, e + 1] + x
                out[rec.seg_start:rec.seg_stop, e + 1] = s * sl[:, e] + c * sl[:, e + 1] + y
        return out

    def _check_insertion_overlaps(self):
        from scipy.spatial import cKDTree

        x, r = self._x, self._r
        bound = self.max_overlap_fraction
        if x.shape[0] > 1:
            pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
            if pairs.size:
                d = np.hypot(*(x[pairs[:, 0]] - x[pairs[:, 1]]).T)
                ov = r[pairs[:, 0]] + r[pairs[:, 1]] - d
                bad = ov > bound * np.minimum(r[pairs[:, 0]], r[pairs[:, 1]])
                if np.any(bad):
                    i, j = pairs[np.argmax(bad)]
                    raise ValueError(
                        f"discs {i} and {j} overlap by {ov[np.argmax(bad)]:.4g} m at insertion, more than "
                        f"max_overlap_fraction={bound} of the smaller radius")
        segs = self._segments_world()
        for s, (ax, ay, bx, by) in enumerate(segs):
            e = np.array([bx - ax, by - ay])
            u = np.clip(((x[:, 0] - ax) * e[0] + (x[:, 1] - ay) * e[1]) / (e @ e), 0.0, 1.0)
            d = np.hypot(ax + u * e[0] - x[:, 0], ay + u * e[1] - x[:, 1])
            bad = (r - d) > bound * r
            if np.any(bad):
                i = int(np.argmax(bad))
                raise ValueError(f"disc {i} overlaps segment {s} by {r[i] - d[i]:.4g} m at insertion, "
                                 f"more than max_overlap_fraction={bound} of its radius")

    def _build(self, restore=None):
        import taichi as ti

        if self._x.shape[0] == 0:
            raise RuntimeError("add discs before stepping the simulation")
        real = real_dtype()
        n = self._x.shape[0]
        self._n = n
        self._dt_cached = self.dt                      # validates a configured dt
        rmax, rmin = float(self._r.max()), float(self._r.min())
        skin = self.skin
        self._skin = skin
        cell = 2.0 * rmax + skin                       # linked cells: >= largest cut-off distance
        dom = self._domain()
        if np.any(self._x < dom[0]) or np.any(self._x > dom[1]):
            k = int(np.argmax(np.any((self._x < dom[0]) | (self._x > dom[1]), axis=1)))
            raise ValueError(f"disc {k} at {self._x[k].tolist()} lies outside the domain {dom.tolist()}")
        ncx = max(1, int(math.ceil((dom[1, 0] - dom[0, 0]) / cell)))
        ncy = max(1, int(math.ceil((dom[1, 1] - dom[0, 1]) / cell)))
        if ncx * ncy > 50_000_000:
            raise ValueError(f"the domain {dom.tolist()} needs {ncx * ncy} cells of {cell:.3g} m; "
                             "give a smaller domain=((xmin, ymin), (xmax, ymax))")
        self._grid = (dom, cell, ncx, ncy)
        # capacities from packing bounds (densest packing of the smallest discs), plus margin
        cap = int(self._cellcap_user or 0)          # discs per cell: no limit unless asked for
        self._rolling = self.law.rolling_friction > 0 or self.wall_law.rolling_friction > 0
        if self._maxn_user:
            maxn = int(self._maxn_user)
        elif restore is not None:
            maxn = _narrow_saved_rows(restore, L.hist_width(self._rolling))
        else:
            # the packing bound (densest packing of the smallest discs around the largest, plus a
            # margin) caps the start; rows grow on demand (_grow_neighbour_rows)
            maxn = min(L.NBR_AUTO_START, int(math.ceil(
                HEX_DENSITY * ((rmax + 2 * rmin + skin) ** 2 - rmax ** 2) / rmin ** 2)) + 3)
        maxs = self.max_segments_per_disc
        self._cap, self._maxn, self._maxs = cap, maxn, maxs
        if maxn > L.NBR_CAP:
            raise ValueError(f"{maxn} neighbour slots per disc (radius ratio {rmax / rmin:.3g}) exceed the "
                             f"engine's {L.NBR_CAP}; pass max_neighbours <= {L.NBR_CAP} or a narrower radius range")
        if restore is None:
            self._check_insertion_overlaps()
        m = self._mass()
        props = np.zeros((n, L.PROPS_W))
        props[:, L.PIM] = 1.0 / m
        props[:, L.PII] = 1.0 / (0.5 * m * self._r ** 2)       # I = m r^2 / 2, kg m^2
        state = np.zeros((n, L.STATE_W))
        state[:, L.SX:L.SY + 1] = self._x
        state[:, L.SVX:L.SVY + 1] = self._v
        state[:, L.SW] = self._w
        state[:, L.SR] = self._r
        state[:, L.SM] = m
        self._state = [ti.ndarray(real, (n, L.STATE_W)), ti.ndarray(real, (n, L.STATE_W))]
        self._blk = self._pair_block_size(n)
        # the substep's per-block rings of force accumulators (kernels._substep): zero between substeps
        self._ring_slots = 1 if self._blk == 1 else min(L.RING_MAX, 1 << (self._blk - 1).bit_length())
        nring = 1 if self._ring_slots == 1 else -(-n // self._blk) * self._ring_slots
        self._ring = ti.ndarray(real, (nring, 4))
        self._ring.fill(0)
        self._props = ti.ndarray(real, (n, L.PROPS_W))
        self._nbr, self._hist = self._neighbour_rows(maxn)   # rebuilt in place (kernels.rebuild)
        self._cells = ti.ndarray(ti.i32, (ncx * ncy + 2 * n,))
        self._wlist = ti.ndarray(ti.i32, (n + 1,))
        rows = restore["wnbr"].shape[0] if restore is not None else self._wall_rows_estimate()
        self._wnbr = [None, None]
        self._whist = [None, None]
        for k in (0, 1):
            self._alloc_wall_table(k, rows)
        self._cur = 0
        if restore is not None:
            state = restore["state"]
            props[:, L.PXR:L.PYR + 1] = restore["xref"]
        self._state[0].from_numpy(np.ascontiguousarray(state, dtype=self._np_real()))
        self._props.from_numpy(np.ascontiguousarray(props, dtype=self._np_real()))
        del state, props
        if restore is not None:
            restore.pop("state")
        self._built = True
        self._pack_geometry()
        if restore is not None:
            # each saved array goes to the device and is dropped (no dtype copy when it already fits)
            for dst, key, dtype in ((self._nbr, "nbr", np.int32), (self._hist, "hist", self._np_real()),
                                    (self._wnbr[0], "wnbr", np.int32), (self._whist[0], "whist", self._np_real()),
                                    (self._wlist, "wlist", np.int32), (self._eacc, "eacc", self._np_real())):
                dst.from_numpy(np.ascontiguousarray(restore.pop(key), dtype=dtype))
            self._geo_dirty = restore.get("geo_dirty", False)
            # the saving run may have cut the pairs into other blocks: both slots of a pair agree
            from . import kernels as K
            K.mirror_history(self._nbr, self._hist, self._n, self._rolling)
        else:
            self._nbr.fill(0)
            self._hist.fill(0)
            self._rebuild()
        self._x = self._v = self._w = None       # the device holds the state from here on

    def _pair_block_size(self, n: int) -> int:
        """Discs per block of the substep's pair pass (kernels._substep): on the CPU about eight
        blocks per thread, so that the threads share the work evenly while few pairs cross a block
        (those are computed twice); 1 elsewhere (every pair computed by both discs, no serial
        order).  ``_pair_block_user`` overrides it (tests)."""
        import taichi as ti

        if getattr(self, "_pair_block_user", None):
            return int(self._pair_block_user)
        cfg = ti.lang.impl.current_cfg()
        if cfg.arch != ti.x64 and cfg.arch != ti.arm64:
            return 1
        threads = max(1, int(cfg.cpu_max_num_threads))
        return max(64, -(-int(n) // (8 * threads)))

    def _wall_rows_estimate(self) -> int:
        """Initial rows of the wall-contact table: one layer of the smallest discs along every
        segment (length / 2 r_min, twice for the skin band), plus a margin; grown when exceeded."""
        seg = self._seg_local
        length = float(np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1]).sum()) if seg.size else 0.0
        return int(min(self._x.shape[0], 2.0 * length / (2.0 * float(self._r.min())) + 64))

    def _alloc_wall_table(self, k: int, rows: int) -> None:
        import taichi as ti

        rows = max(int(rows), 1)
        self._wnbr[k] = ti.ndarray(ti.i32, (rows, self._maxs + 1))
        self._wnbr[k].fill(0)
        self._whist[k] = ti.ndarray(real_dtype(), (rows, L.HS_W * self._maxs))
        self._whist[k].fill(0)

    def _np_real(self):
        return np.float64 if current()[1] == "f64" else np.float32

    def _pack_geometry(self):
        """(Re)write the packed parameter/geometry array and the per-segment ints."""
        import taichi as ti

        real = real_dtype()
        nb, ns = len(self._bodies), self._seg_local.shape[0]
        dom, cell, ncx, ncy = self._grid
        geo = np.zeros(L.NPARAM + L.BODY_W * max(nb, 1) + L.SEG_W * max(ns, 1))
        for off, law in ((0, self.law), (L.WALL, self.wall_law)):
            geo[off + L.K_N] = law.k_n
            geo[off + L.ZETA] = law.damping_ratio
            geo[off + L.K_T] = law.k_t
            geo[off + L.MU] = law.friction
            geo[off + L.MU_R] = law.rolling_friction
            geo[off + L.COH] = law.cohesion_N
            geo[off + L.CLIP] = 1.0 if law.clip_normal else 0.0
            geo[off + L.CN] = 2.0 * law.damping_ratio * math.sqrt(law.k_n)   # gamma_n / sqrt(m_eff)
            geo[off + L.CT] = 2.0 * law.damping_ratio * math.sqrt(law.k_t)
        geo[L.GX], geo[L.GY] = self.gravity
        geo[L.DT] = self._dt_cached
        geo[L.SKIN] = self._skin
        geo[L.OVL] = self.max_overlap_fraction
        geo[L.XMIN], geo[L.YMIN] = dom[0]
        geo[L.XMAX], geo[L.YMAX] = dom[1]
        geo[L.CELL], geo[L.NCX], geo[L.NCY] = cell, ncx, ncy
        geo[L.MAXN], geo[L.MAXS], geo[L.NSEG], geo[L.NBODY] = self._maxn, self._maxs, ns, nb
        geo[L.CELLCAP] = self._cap
        geo[L.DAMP] = self._damp
        geo[L.BLK] = self._blk
        geo[L.RING] = self._ring_slots
        ob = L.NPARAM
        os_ = ob + L.BODY_W * max(nb, 1)
        geo[L.OB], geo[L.OS] = ob, os_
        for rec in self._bodies:
            x, y, a, vx, vy, w = rec.pose
            gb = ob + L.BODY_W * rec.index
            geo[gb + L.BX], geo[gb + L.BY], geo[gb + L.BVX], geo[gb + L.BVY], geo[gb + L.BW] = x, y, vx, vy, w
            geo[gb + L.BS0], geo[gb + L.BS1] = rec.seg_start, rec.seg_stop   # box: by each rebuild
        if ns:
            world = self._segments_world()
            seg = np.c_[world, self._seg_local].reshape(-1)
            geo[os_:os_ + L.SEG_W * ns] = seg
        iaux = np.zeros(L.NFLAG + L.SEGI_W * max(ns, 1), dtype=np.int32)
        iaux[L.NFLAG:L.NFLAG + L.SEGI_W * ns] = self._seg_int.reshape(-1)
        self._geo = ti.ndarray(real, geo.shape)
        self._geo.from_numpy(geo.astype(self._np_real()))
        self._iaux = ti.ndarray(ti.i32, iaux.shape)
        self._iaux.from_numpy(iaux)
        old = getattr(self, "_eacc", None)
        eacc = np.zeros(self._n + max(nb, 1))
        if old is not None:
            prev = old.to_numpy()
            k = min(prev.size, eacc.size)
            eacc[:k] = prev[:k]
        self._eacc = ti.ndarray(real, eacc.shape)
        self._eacc.from_numpy(eacc.astype(self._np_real()))
        self._wrench_buf = np.zeros((max(len(self._tags), 1), 3), dtype=self._np_real())
        old_acc = getattr(self, "_tagacc", None)
        self._tagacc = np.zeros((max(len(self._tags), 1), 3), dtype=np.float64)
        if old_acc is not None:
            self._tagacc[:old_acc.shape[0]] = old_acc
        self._geo_dirty = False
        self._pending_pose = None                    # the poses are in geo now

    def _ensure(self):
        if not self._built:
            self._build()
        elif self._geo_dirty:
            self._pack_geometry()
            self._rebuild()

    # ------------------------------------------------------------------ stepping
    def _rebuild(self):
        """Full rebuild: linked cells, every disc's list and the wall table."""
        from . import kernels as K

        c = self._cur
        self._list_walls(lambda: K.rebuild(
            self._state[c], self._props, self._cells, self._nbr, self._hist, self._wnbr[0],
            self._whist[0], self._wnbr[1], self._whist[1], self._geo, self._iaux, self._wlist, self._n,
            self._rolling))
        self.rebuilds += 1

    def _rebuild_walls(self):
        """The wall table alone (a body moved half the skin; the discs' lists are still valid)."""
        from . import kernels as K

        c = self._cur
        self._list_walls(lambda: K.rebuild_walls(
            self._state[c], self._props, self._cells, self._nbr, self._wnbr[0], self._whist[0],
            self._wnbr[1], self._whist[1], self._geo, self._iaux, self._wlist, self._n))
        self.wall_rebuilds += 1

    def _list_walls(self, launch):
        """Run a rebuild kernel, growing the wall table until it fits, then swap the tables and
        reset the bodies' displacement bound."""
        self._flush_pose()
        while True:
            ret = launch()
            flags, near = ret & L.FLAG_MASK, ret >> 8
            if flags & L.ERRORS == L.NBR_OVERFLOW and not self._maxn_user:
                need = int(self._iaux.to_numpy()[L.FLAG_NEED])
                if need <= L.NBR_CAP:           # rows too narrow: widen them, then list again
                    self._grow_neighbour_rows(min(L.NBR_CAP, need + 2))
                    continue
            if flags & L.ERRORS or not flags & L.WALL_OVERFLOW:
                break
            self._alloc_wall_table(1, int(1.5 * near) + 64)     # grow, then list again
        self._wnbr.reverse()
        self._whist.reverse()
        if self._wnbr[1].shape[0] < self._wnbr[0].shape[0]:   # both buffers keep the larger size
            self._alloc_wall_table(1, self._wnbr[0].shape[0])
        for rec in self._bodies:
            rec.pose_at_rebuild = (rec.pose[0], rec.pose[1], rec.pose[2])
        self._body_disp = 0.0
        if flags & L.ERRORS:
            self._raise(flags)

    def _grow_neighbour_rows(self, maxn: int):
        """Widen every disc's neighbour and history row to maxn slots, keeping their contents (a
        rebuild found a disc with more partners than the rows hold)."""
        from . import kernels as K

        nbr, hist = self._neighbour_rows(maxn)
        K.widen_rows(self._nbr, self._hist, nbr, hist, self._n, self._maxn, maxn, self._rolling)
        self._nbr, self._hist, self._maxn = nbr, hist, maxn
        K.set_geo(self._geo, L.MAXN, float(maxn))
        self.neighbour_row_growths += 1

    def _neighbour_rows(self, maxn: int):
        """Unfilled neighbour rows (n x (maxn + 2) ints) and history rows (n x hist_width * maxn)."""
        import taichi as ti

        return (ti.ndarray(ti.i32, (self._n, maxn + 2)),
                ti.ndarray(real_dtype(), (self._n, L.hist_width(self._rolling) * maxn)))

    def _flush_pose(self):
        """Write a pose still waiting for the next substep launch into geo with its own kernel."""
        p = self._pending_pose
        if p is not None:
            self._pending_pose = None
            _kernels().set_pose(self._geo, *p)

    def _raise(self, flags):
        aux = self._iaux.to_numpy()
        st = self._state[self._cur].to_numpy()
        i, other = int(aux[L.FLAG_DISC]), int(aux[L.FLAG_OTHER])
        where = f" at t={self.time:.6g} s (step {self._steps})"
        pos = lambda k: st[k, :2].tolist() if 0 <= k < self._n else "?"
        msgs = []
        if flags & L.NONFINITE:
            msgs.append(f"disc {i} has a non-finite position {pos(i)}; the time step may be too large")
        if flags & L.OUTSIDE:
            dom = self._grid[0]
            msgs.append(f"disc {i} at {pos(i)} left the domain {dom.tolist()}; give a larger "
                        "Simulation(domain=((xmin, ymin), (xmax, ymax)))")
        if flags & L.OVERLAP:
            what = f"disc {other}" if other >= 0 else f"segment {-1 - other}"
            msgs.append(f"disc {i} at {pos(i)} overlaps {what} by more than max_overlap_fraction="
                        f"{self.max_overlap_fraction} of the smaller radius")
        if flags & L.CELL_OVERFLOW:
            msgs.append(f"cell {int(aux[L.FLAG_CELL])} holds {i} discs, more than cell_capacity={self._cap}; "
                        "pass a larger cell_capacity (or None: no limit)")
        if flags & L.NBR_OVERFLOW:
            if self._maxn_user:
                msgs.append(f"disc {i} at {pos(i)} has {other} neighbours, more than max_neighbours="
                            f"{self._maxn}; pass a larger max_neighbours (or None: grown as needed)")
            else:
                msgs.append(f"disc {i} at {pos(i)} has {other} neighbours, more than the engine's "
                            f"{L.NBR_CAP}; use a narrower radius range")
        if flags & L.SEG_OVERFLOW:
            msgs.append(f"disc {i} at {pos(i)} is near {other} segments, more than "
                        f"max_segments_per_disc={self._maxs}; pass a larger max_segments_per_disc")
        raise DEMError("; ".join(msgs) + where)

    def step(self, n: int = 1) -> None:
        """Advance n time steps of size dt."""
        n = int(n)
        if n < 0:
            raise ValueError(f"step(n={n}): n must be >= 0")
        self._ensure()
        # Verlet lists with skin s: a disc's list (partners within r_i + r_j + s) holds while every
        # disc is within s/2 of its position at the last full rebuild (checked in the kernel); the
        # wall table (segments within r_i + s + e_i, e_i that displacement when it was listed)
        # holds while, in addition, every body has moved less than s/2 since, so a body's motion
        # alone relists only the wall table
        half = 0.5 * self._skin
        thr2 = half * half
        rolling = self._rolling
        energy = self.track_energy
        left = n
        while left > 0:
            if self._body_disp >= half:
                self._rebuild_walls()
            pose = self._pending_pose or _NO_POSE
            self._pending_pose = None
            c = self._cur
            kern = _launchers()[1 if left >= 4 else 0]
            ret = kern(self._state[c], self._state[1 - c], self._props, self._nbr, self._hist,
                       self._wnbr[0], self._whist[0], self._geo, self._iaux, self._eacc, self._tagacc,
                       self._ring, self._n, thr2, rolling, energy, *pose)
            done = ret >> 16
            flags = ret & 0xFFFF
            self._cur = c ^ (done & 1)
            self._steps += done
            left -= done
            if flags:
                if flags & L.ERRORS:
                    self._raise(flags)
                self._rebuild()

    def advance(self, seconds: float) -> int:
        """Step for ``seconds`` of simulated time (rounded to whole steps); returns the steps taken."""
        if not (math.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"advance(seconds={seconds!r}) must be >= 0")
        self._ensure()
        n = int(round(seconds / self._dt_cached))
        self.step(n)
        return n

    def settle(self, ke_per_disc_J: float = 1e-6, *, max_time_s: float = 10.0,
               check_every_s: float = 0.01, quench: bool = False) -> float:
        """Step until the kinetic energy per disc is below ``ke_per_disc_J`` [J]; see
        :func:`taichi_dem.settle`.  Returns the simulated time spent [s]."""
        from .prep import settle

        return settle(self, ke_per_disc_J, max_time_s=max_time_s, check_every_s=check_every_s,
                      quench=quench)

    def zero_velocities(self) -> None:
        """Stop every disc (v = 0, omega = 0); contact springs are kept.  For bed preparation."""
        self._ensure()
        _kernels().zero_velocities(self._state[self._cur], self._n)

    # ------------------------------------------------------------------ bodies
    def _set_body_pose(self, rec: BodyRecord, x, y, angle, vx, vy, omega):
        isf = math.isfinite
        if not (isf(x) and isf(y) and isf(angle) and isf(vx) and isf(vy) and isf(omega)):
            raise ValueError(f"set_pose: every value must be finite, got x={x!r}, y={y!r}, angle={angle!r}, "
                             f"vx={vx!r}, vy={vy!r}, omega={omega!r}")
        if rec.static:
            raise ValueError("set_pose: a static wall cannot be moved; use add_body for a moving segment")
        p = rec.pose
        p[0], p[1], p[2], p[3], p[4], p[5] = x, y, angle, vx, vy, omega
        if not self._built or self._geo_dirty:
            return                                   # packed on the next step
        if self._pending_pose is not None and self._pending_pose[0] != rec.index:
            self._flush_pose()                       # one pose rides in a launch; others go alone
        # written into geo by the next substep launch (or by _flush_pose before anything else reads it)
        self._pending_pose = (rec.index, x, y, math.cos(angle), math.sin(angle), vx, vy, omega)
        d = rec.displacement_since_rebuild()
        if d > self._body_disp:
            self._body_disp = d

    def _reduce_wrench(self, about):
        """(n_tags, 3): fx, fy [N] and moment about ``about`` [N m] of the discs on each tag, from the
        per-tag sums the last substep accumulated inside its kernel (moment about the domain centre
        X, shifted on the host: M_p = M_X - (p - X) x F)."""
        self._ensure()
        acc = self._tagacc
        dom = self._grid[0]
        ox = float(about[0]) - 0.5 * (dom[0, 0] + dom[1, 0])
        oy = float(about[1]) - 0.5 * (dom[0, 1] + dom[1, 1])
        out = acc.copy()
        out[:, 2] -= ox * acc[:, 1] - oy * acc[:, 0]
        return out

    def _reduce_wrench_from_contacts(self, about):
        """The same from the stored per-contact forces (a serial kernel); a cross-check for tests."""
        from . import kernels as K

        self._ensure()
        buf = self._wrench_buf
        K.wrench(self._wnbr[0], self._whist[0], self._iaux, self._wlist, buf, float(about[0]),
                 float(about[1]))
        return buf.astype(np.float64)

    def _body_work(self, b):
        if not self.track_energy:
            raise RuntimeError("body work needs Simulation(track_energy=True)")
        self._ensure()
        return float(self._eacc.to_numpy()[self._n + b])

    # ------------------------------------------------------------------ state queries
    def _state_np(self):
        if not self._built:
            st = np.zeros((self._x.shape[0], L.STATE_W))
            st[:, :2], st[:, 2:4], st[:, 4] = self._x, self._v, self._w
            return st
        return np.asarray(self._state[self._cur].to_numpy(), dtype=np.float64)   # no second copy in f64

    def positions(self) -> np.ndarray:
        """Disc centres (N, 2) [m]."""
        return self._state_np()[:, L.SX:L.SY + 1].copy()

    def velocities(self) -> np.ndarray:
        """Disc velocities (N, 2) [m/s]."""
        return self._state_np()[:, L.SVX:L.SVY + 1].copy()

    def spins(self) -> np.ndarray:
        """Disc angular velocities (N,) [rad/s], counter-clockwise positive."""
        return self._state_np()[:, L.SW].copy()

    def radii(self) -> np.ndarray:
        return self._r.copy()

    def masses(self) -> np.ndarray:
        """Disc masses (N,) [kg] = density pi r^2 thickness."""
        return self._mass()

    def contact_force_magnitudes(self) -> np.ndarray:
        """Per disc, the sum over its contacts of the normal force |F_n| [N] in the last step
        (force-chain colouring, VTK output)."""
        return self._state_np()[:, L.SF].copy()

    def kinetic_energy(self) -> float:
        """Translational + rotational kinetic energy [J]."""
        return self.energies()["kinetic_J"]

    def energies(self) -> dict:
        """kinetic_J, gravity_potential_J (zero at the origin), elastic_J (contact springs),
        dissipated_J (damping + friction, needs track_energy=True, else 0), and
        body_work_J (list, work done by each body on the discs)."""
        from . import kernels as K

        self._ensure()
        self._flush_pose()
        out = np.zeros(4, dtype=self._np_real())
        K.energies(self._state[self._cur], self._nbr, self._hist, self._wnbr[0], self._whist[0],
                   self._geo, self._eacc, out, self._n, self._rolling)
        e = self._eacc.to_numpy() if self.track_energy else None
        return dict(kinetic_J=float(out[0]), gravity_potential_J=float(out[1]), elastic_J=float(out[2]),
                    dissipated_J=float(out[3]),
                    body_work_J=[float(e[self._n + b.index]) if e is not None else 0.0 for b in self._bodies])

    def array_bytes(self) -> dict:
        """Bytes held by the engine's Taichi arrays, by array (state, props, neighbours, history,
        wall_table, cells, other) and ``total``; ``per_disc`` = total / N.  Excludes the Taichi
        runtime's own fixed allocation."""
        self._ensure()
        item = 8 if current()[1] == "f64" else 4

        def nb(a, size):
            return int(np.prod(a.shape)) * size

        out = dict(state=sum(nb(a, item) for a in self._state), props=nb(self._props, item),
                   neighbours=nb(self._nbr, 4), history=nb(self._hist, item),
                   wall_table=sum(nb(a, 4) for a in self._wnbr) + sum(nb(a, item) for a in self._whist),
                   cells=nb(self._cells, 4),
                   other=nb(self._wlist, 4) + nb(self._ring, item) + nb(self._eacc, item) + nb(self._geo, item)
                   + nb(self._iaux, 4))
        out["total"] = sum(out.values())
        out["per_disc"] = out["total"] / self._n
        return out

    def neighbour_pairs(self) -> np.ndarray:
        """(P, 2) pairs i < j in the current Verlet lists (for checks against brute force)."""
        self._ensure()
        nb = self._nbr.to_numpy()
        cnt = nb[:, 0]
        rows = np.repeat(np.arange(self._n), cnt)
        cols = np.concatenate([nb[i, 1:1 + cnt[i]] for i in range(self._n)]) if self._n else np.zeros(0, int)
        p = np.c_[rows, cols]
        return p[p[:, 0] < p[:, 1]]

    def contact_pairs(self) -> np.ndarray:
        """(P, 2) pairs i < j of discs overlapping now, from the Verlet lists."""
        p = self.neighbour_pairs()
        x = self.positions()
        d = np.hypot(*(x[p[:, 0]] - x[p[:, 1]]).T)
        return p[d < self._r[p[:, 0]] + self._r[p[:, 1]]]

    # ------------------------------------------------------------------ persistence
    def _config(self) -> dict:
        return dict(format_version=FORMAT_VERSION, law=self.law.to_dict(), wall_law=self.wall_law.to_dict(),
                    gravity=list(self.gravity), thickness_m=self.thickness_m, dt=self._dt_user,
                    dt_fraction=self.dt_fraction, skin=self._skin_user,
                    max_overlap_fraction=self.max_overlap_fraction, max_neighbours=self._maxn_user,
                    max_segments_per_disc=self.max_segments_per_disc, cell_capacity=self._cellcap_user,
                    track_energy=self.track_energy, background_damping_per_s=self._damp,
                    domain=None if self._domain_user is None else self._domain_user.tolist(),
                    precision=current()[1])

    def save(self, path) -> None:
        """Write the whole state (discs, contact history, walls, bodies and their poses, time) to
        ``path`` (.npz), atomically: a temp file in the same folder, then os.replace."""
        self._ensure()
        bodies = [dict(index=b.index, seg_start=b.seg_start, seg_stop=b.seg_stop,
                       tag_names=[str(t) for t in b.tag_names], tag_ids=list(b.tag_ids),
                       radius_m=b.radius_m, static=b.static, pose=list(b.pose),
                       pose_at_rebuild=list(b.pose_at_rebuild)) for b in self._bodies]
        meta = dict(config=self._config(), bodies=bodies, tags=[[b, str(t)] for b, t in self._tags],
                    steps=self._steps, t0=self._t0, dt=self._dt_cached, body_disp=self._body_disp,
                    rebuilds=self.rebuilds, wall_rebuilds=self.wall_rebuilds,
                    neighbour_row_growths=self.neighbour_row_growths, maxn=self._maxn,
                    maxs=self._maxs)
        f64 = lambda a: np.asarray(a, dtype=np.float64)
        # (name, thunk): each array is copied off the device only while it is written, so saving
        # costs one array's host copy at a time, not the whole state's (np.load reads the .npz)
        items = [("meta", lambda: np.array(json.dumps(meta))),
                 ("state", lambda: f64(self._state[self._cur].to_numpy())),
                 ("xref", lambda: f64(self._props.to_numpy()[:, L.PXR:L.PYR + 1])),
                 ("radius", lambda: self._r), ("density", lambda: self._rho),
                 ("nbr", lambda: self._nbr.to_numpy()), ("hist", lambda: f64(self._hist.to_numpy())),
                 ("wlist", lambda: self._wlist.to_numpy()), ("wnbr", lambda: self._wnbr[0].to_numpy()),
                 ("whist", lambda: f64(self._whist[0].to_numpy())), ("eacc", lambda: f64(self._eacc.to_numpy())),
                 ("seg_local", lambda: self._seg_local), ("seg_int", lambda: self._seg_int),
                 ("tagacc", lambda: self._tagacc)]
        path = os.fspath(path)
        folder = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp_", suffix=".npz")
        try:
            with os.fdopen(fd, "wb") as f, zipfile.ZipFile(f, "w", zipfile.ZIP_STORED, allowZip64=True) as z:
                for name, get in items:
                    with z.open(name + ".npy", "w", force_zip64=True) as out:
                        np.lib.format.write_array(out, np.asanyarray(get()), allow_pickle=False)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.remove(tmp)
            raise

    @classmethod
    def load(cls, path) -> "Simulation":
        """Rebuild a Simulation saved by :meth:`save`; continuing it reproduces the run.  Walls and
        bodies come back (their handles via ``sim.walls`` and ``sim.bodies``); more may be added
        before the next step."""
        with np.load(os.fspath(path), allow_pickle=False) as z:
            return cls._load_from(z, path)

    @classmethod
    def _load_from(cls, z, path) -> "Simulation":
        data = _LazyArrays(z)          # each array read from the file when the build needs it
        meta = json.loads(str(data["meta"]))
        cfg = meta["config"]
        if cfg.get("format_version") == 1:
            data = {k: z[k] for k in z.files}
            _upgrade_v1(data, meta)
        elif cfg.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{path}: written in save format {cfg.get('format_version')}, this taichi_dem reads "
                             f"format {FORMAT_VERSION}; regenerate the file (a coupled run's bed cache does so "
                             "by itself)")
        if current() is not None and cfg["precision"] != current()[1]:
            raise ValueError(f"{path} was written in {cfg['precision']}; this process runs {current()[1]}")
        sim = cls(law=LinearSpringDashpot(**cfg["law"]), gravity=tuple(cfg["gravity"]),
                  thickness_m=cfg["thickness_m"], dt=cfg["dt"], wall_law=LinearSpringDashpot(**cfg["wall_law"]),
                  domain=cfg["domain"], dt_fraction=cfg["dt_fraction"], skin=cfg["skin"],
                  max_overlap_fraction=cfg["max_overlap_fraction"], max_neighbours=cfg["max_neighbours"],
                  max_segments_per_disc=meta["maxs"], cell_capacity=cfg["cell_capacity"],
                  track_energy=cfg["track_energy"],
                  background_damping_per_s=cfg.get("background_damping_per_s", 0.0))
        st = data["state"]
        sim._x, sim._v, sim._w = st[:, :2], st[:, 2:4], st[:, 4]        # views; dropped after the build
        del st
        sim._r, sim._rho = data["radius"], data["density"]
        sim._seg_local, sim._seg_int = data["seg_local"].reshape(-1, 4), data["seg_int"].reshape(-1, 4)
        sim._tags = [(int(b), t) for b, t in meta["tags"]]
        for bd in meta["bodies"]:
            rec = BodyRecord(bd["index"], bd["seg_start"], bd["seg_stop"], tuple(bd["tag_names"]),
                             tuple(bd["tag_ids"]), bd["radius_m"], bd["static"], list(bd["pose"]),
                             tuple(bd["pose_at_rebuild"]))
            sim._bodies.append(rec)
            sim._handles.append(Wall(sim, rec) if rec.static else Body(sim, rec))
        sim._steps, sim._t0 = int(meta["steps"]), float(meta["t0"])   # time = t0 + steps dt, as before
        sim.rebuilds = int(meta["rebuilds"])
        sim.wall_rebuilds = int(meta.get("wall_rebuilds", 0))
        sim.neighbour_row_growths = int(meta.get("neighbour_row_growths", 0))
        data["maxn"] = int(meta["maxn"])
        sim._build(restore=data)       # it pops each saved array as it moves it to the device
        sim._dt_cached = float(meta["dt"])
        sim._body_disp = float(meta["body_disp"])
        sim._pack_geometry()
        sim._tagacc[:] = data["tagacc"]
        return sim

    @property
    def walls(self) -> list:
        return [h for h in self._handles if isinstance(h, Wall)]

    @property
    def bodies(self) -> list:
        return [h for h in self._handles if isinstance(h, Body)]

"""The scene: the model (laws, gravity, thickness, time step) and the host-side discs, walls and
bodies with their validation, as given before the first step.

Everything here is plain numpy; :mod:`taichi_dem.arrays` moves it to the device when the first step
(or query of the state) needs it.  After that the discs are the device's (``add_discs`` refuses),
while walls and bodies may still be added (a saved bed gets its bucket).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import layout as L
from .bodies import Body, BodyRecord, Wall
from .clumps import check_template, template_properties
from .params import LinearSpringDashpot
from .runtime import current

Z_MAX = 6                                           # contacts per disc in a dense 2-D packing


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


class Scene:
    """The model and the host-side scene of a :class:`taichi_dem.Simulation` (its first base)."""

    def __init__(self, law: LinearSpringDashpot, gravity=(0.0, -9.81), thickness_m: float = 1.0,
                 dt: float | None = None, *, wall_law: LinearSpringDashpot | None = None,
                 domain=None, dt_fraction: float = 1.0 / 25.0, skin: float | None = None,
                 max_overlap_fraction: float = 0.25, max_neighbours: int | None = None,
                 max_segments_per_disc: int = 6, cell_capacity: int | None = None,
                 track_energy: bool = False, background_damping_per_s: float = 0.0,
                 pair_block: int | None = None, wall_rows: int | None = None):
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
        if pair_block is not None and not (isinstance(pair_block, int) and pair_block >= 1):
            raise ValueError(f"pair_block={pair_block!r} must be a whole number >= 1 or None for automatic")
        if wall_rows is not None and not (isinstance(wall_rows, int) and wall_rows >= 1):
            raise ValueError(f"wall_rows={wall_rows!r} must be a whole number >= 1 or None for automatic")
        if wall_law is not None and wall_law.cohesion_range_m > 0.0:
            raise ValueError(f"wall_law.cohesion_range_m={wall_law.cohesion_range_m!r}: bridges are "
                             "disc-disc only; give the wall law cohesion_range_m=0")
        if skin is not None and law.cohesion_range_m > 0.0 and not skin > law.cohesion_range_m:
            raise ValueError(f"skin={skin!r} must exceed law.cohesion_range_m={law.cohesion_range_m!r} (m): "
                             "a bridged pair must stay in the Verlet lists until it ruptures")
        if wall_law is not None and wall_law.bonds:
            raise ValueError(f"wall_law.bond_strength_N={wall_law.bond_strength_N!r}: bonds are disc-disc "
                             "only; give the wall law bond_strength_N=0")
        if skin is not None and law.bonds and not skin > law.bond_break_gap_m:
            raise ValueError(f"skin={skin!r} must exceed law.bond_strength_N / law.k_n = "
                             f"{law.bond_break_gap_m!r} (m): a bonded pair must stay in the Verlet lists "
                             "until it breaks")
        self.law = law
        if wall_law is None and law.bonds:
            wall_law = dataclasses.replace(law, bond_strength_N=0.0, bond_shear_strength_N=None)
        if wall_law is None and law.cohesion_range_m > 0.0:
            wall_law = dataclasses.replace(law, cohesion_range_m=0.0)    # walls: the contact pull only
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
        # discs per block of the substep's pair pass, read when the arrays are built (None: about
        # eight blocks per CPU thread, 1 off the CPU; see Arrays._pair_block_size).  It changes the
        # order of force sums only, never the physics
        self.pair_block = pair_block
        # rows the wall-contact table starts with (None: one layer of discs along every segment);
        # it grows when more discs come near segments (wall_table_growths counts it)
        self.wall_rows = wall_rows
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
        # clumps: per disc its clump (-1: a free disc) and, for members, its share of the clump
        # mass [kg]; per clump its row (layout CX..CD) and members (count, disc ids); constant
        # after the build but for the clump's state, which the device holds from then on
        self._cof = np.zeros(0, dtype=np.int64)
        self._cshare = np.zeros(0)
        self._clump = np.zeros((0, L.CLUMP_W))
        self._cmem = np.zeros((0, 1 + L.MAX_MEMBERS), dtype=np.int64)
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
        self._body_disp = 0.0           # largest body displacement since the wall table was listed, m
        self._pending_pose = None       # (body, x, y, cos, sin, vx, vy, omega) for the next launch
        self.rebuilds = 0               # full neighbour-list rebuilds
        self.wall_rebuilds = 0          # wall-table-only rebuilds (a body moved, the discs did not)
        self.neighbour_row_growths = 0  # times the neighbour rows were widened (max_neighbours=None)
        self.wall_table_growths = 0     # times the wall-contact table was enlarged
        self._centre = None             # the domain centre (m), where the kernels sum moments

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
        self._cof = np.concatenate([self._cof, np.full(n, -1, dtype=np.int64)])
        self._cshare = np.concatenate([self._cshare, np.zeros(n)])
        return np.arange(start, start + n)

    def add_clumps(self, x, members, density, *, angle=None, scale=None, v=None, omega=None) -> np.ndarray:
        """Add M rigid clumps of one template: centres of mass x (M, 2) [m]; members (K, 3) rows
        (dx, dy, r) [m] in the clump frame, 2 <= K <= 4 overlapping discs forming one connected body
        (the offsets are taken from the template's area centroid, so x is the centre of mass);
        density (M,) or scalar [kg/m^3]; angle (M,) initial rotation [rad] (default 0); scale (M,)
        factor on offsets and radii (default 1); v (M, 2) [m/s], omega (M,) [rad/s].  Mass and
        moment of inertia are those of the union of the member discs (overlaps counted once,
        :func:`taichi_dem.clumps.union_moments`).  The members become discs K c .. K c + K - 1 of
        this call's clumps, after the discs already added; returns the clump indices."""
        if self._built:
            raise RuntimeError("add_clumps must come before the first step or query of the state")
        tmpl = check_template(members)
        x = _as_real_array("x", x, (2,))
        m = x.shape[0]
        rho = _as_real_array("density", density, (), m)
        if np.any(rho <= 0):
            k = int(np.argmax(rho <= 0))
            raise ValueError(f"density[{k}]={float(rho[k])!r} must be > 0 (kg/m^3)")
        ang = np.zeros(m) if angle is None else _as_real_array("angle", angle, (), m)
        sc = np.ones(m) if scale is None else _as_real_array("scale", scale, (), m)
        if np.any(sc <= 0):
            k = int(np.argmax(sc <= 0))
            raise ValueError(f"scale[{k}]={float(sc[k])!r} must be > 0")
        v = np.zeros((m, 2)) if v is None else _as_real_array("v", v, (2,), m)
        w = np.zeros(m) if omega is None else _as_real_array("omega", omega, (), m)
        off, r, area, j_c, share = template_properties(tmpl)
        k = r.size
        t = self.thickness_m
        mass = rho * area * sc ** 2 * t                       # M = rho A t, A = union area, kg
        inertia = rho * j_c * sc ** 4 * t                     # I = rho J t, J = int |p - G|^2 dA, kg m^2
        c, s = np.cos(ang), np.sin(ang)
        rows = np.zeros((m, L.CLUMP_W))
        rows[:, L.CX:L.CY + 1] = x
        rows[:, L.CA] = ang
        rows[:, L.CVX:L.CVY + 1] = v
        rows[:, L.CW] = w
        rows[:, L.CM] = mass
        rows[:, L.CI] = inertia
        rows[:, L.CCOS], rows[:, L.CSIN] = c, s
        d = sc[:, None, None] * off[None]                    # (M, K, 2) clump-frame offsets, m
        rows[:, L.CD:L.CD + 2 * k] = d.reshape(m, 2 * k)
        wx = c[:, None] * d[..., 0] - s[:, None] * d[..., 1]  # world-frame offsets R(angle) d, m
        wy = s[:, None] * d[..., 0] + c[:, None] * d[..., 1]
        start = self._x.shape[0]
        ids = start + np.arange(m * k).reshape(m, k)
        cm = np.full((m, 1 + L.MAX_MEMBERS), -1, dtype=np.int64)
        cm[:, 0] = k
        cm[:, 1:1 + k] = ids
        c0 = self._clump.shape[0]
        self._x = np.vstack([self._x, np.c_[(x[:, 0:1] + wx).ravel(), (x[:, 1:2] + wy).ravel()]])
        # member velocity v + omega x r, m/s
        self._v = np.vstack([self._v, np.c_[(v[:, 0:1] - w[:, None] * wy).ravel(),
                                            (v[:, 1:2] + w[:, None] * wx).ravel()]])
        self._w = np.concatenate([self._w, np.repeat(w, k)])
        self._r = np.concatenate([self._r, (sc[:, None] * r[None]).ravel()])
        self._rho = np.concatenate([self._rho, np.repeat(rho, k)])
        self._cof = np.concatenate([self._cof, np.repeat(c0 + np.arange(m), k)])
        self._cshare = np.concatenate([self._cshare, (mass[:, None] * share[None]).ravel()])
        self._clump = np.vstack([self._clump, rows])
        self._cmem = np.vstack([self._cmem, cm])
        return np.arange(c0, c0 + m)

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

    @property
    def n_clumps(self) -> int:
        return int(self._cmem.shape[0])

    def _mass(self):
        """Per disc [kg]: rho pi r^2 t for a free disc, its share of the clump mass for a member."""
        m = self._rho * math.pi * self._r ** 2 * self.thickness_m       # m = rho pi r^2 t, kg
        mem = self._cof >= 0
        m[mem] = self._cshare[mem]
        return m

    def _state_mass(self):
        """The mass in each disc's state row [kg]: its own, or its clump's for a member (the
        contact law's effective mass; the clump moves as one body)."""
        m = self._mass()
        mem = self._cof >= 0
        m[mem] = self._clump[self._cof[mem], L.CM]
        return m

    def _clump_light_mass(self) -> np.ndarray:
        """Per clump the least effective mass a contact on it can see [kg]: at a point p with
        normal or tangent e, 1/m_eff = 1/M + ((p - X) x e)^2 / I <= 1/M + rho^2 / I, rho the
        farthest member surface point from the centre of mass (max |d_k| + r_k)."""
        if self.n_clumps == 0:
            return np.zeros(0)
        cm = self._cmem
        ids = np.where(cm[:, 1:] >= 0, cm[:, 1:], 0)
        d = self._clump[:, L.CD:].reshape(-1, L.MAX_MEMBERS, 2)
        rho = np.where(cm[:, 1:] >= 0, np.hypot(d[..., 0], d[..., 1]) + self._r[ids], 0.0).max(axis=1)
        return 1.0 / (1.0 / self._clump[:, L.CM] + rho ** 2 / self._clump[:, L.CI])

    def contact_time(self) -> float:
        """Duration [s] of the stiffest binary contact: the lightest pair of discs (m_eff = m/2) or
        the lightest disc on a segment (m_eff = m), with the stiffest mode: normal k_n or tangential
        3 k_t (a disc's rotation adds r^2/I = 2/m to 1/m, so the tangential mode sees 3 k_t / m_eff).
        A clump counts with the least effective mass a contact on it can see,
        1/(1/M + rho_max^2/I) (:meth:`_clump_light_mass`), below its smallest member's share.
        t_c = pi / (omega_0 sqrt(1 - zeta^2)) (Schwager & Poeschel 2008, Eq. 7)."""
        if self._r.size == 0:
            raise RuntimeError("add discs before asking for the time step")
        free = self._cof < 0
        m_min = float(np.min(np.concatenate([self._mass()[free], self._clump_light_mass()])))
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
        # a bridged or bonded pair stays listed while its gap is under the skin (neighbours.rebuild)
        rmax = float(np.max(self._r)) if len(self._r) else 0.0       # no discs yet: the range alone
        return max(0.25 * rmax, 1.25 * self.law.cohesion_range_m, 2.0 * self.law.bond_break_gap_m)

    def radii(self) -> np.ndarray:
        """Disc radii (N,) [m]."""
        return self._r.copy()

    def masses(self) -> np.ndarray:
        """Disc masses (N,) [kg] = density pi r^2 thickness; for a clump member its share of the
        clump mass, M r_k^2 / sum r^2 (so the masses add up to the total mass)."""
        return self._mass()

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
                cof = self._cof
                own = cof[pairs[:, 0]]
                pairs = pairs[(own < 0) | (own != cof[pairs[:, 1]])]   # a clump's members overlap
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

    @property
    def walls(self) -> list:
        return [h for h in self._handles if isinstance(h, Wall)]

    @property
    def bodies(self) -> list:
        return [h for h in self._handles if isinstance(h, Body)]

"""The engine: stepping (the substep launches, with a staged body pose riding in each), the
neighbour-list rebuild policy, and the queries of the state.

Verlet lists with skin s: a disc's list (partners within r_i + r_j + s) holds while every disc is
within s/2 of its position at the last full rebuild (checked in the substep kernel, which flags a
rebuild); the wall table (segments within r_i + s + e_i, e_i that displacement when it was
listed) holds while, in addition, every body has moved less than s/2 since, so a body's motion
alone relists only the wall table.
"""
from __future__ import annotations

import math

import numpy as np

from . import layout as L
from .errors import DEMError, describe

NO_POSE = (-1, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0)   # a substep launch's "no body to place"

_K = None


def _kernels():
    """The kernels module, imported on first use (it needs Taichi started)."""
    global _K
    if _K is None:
        from . import kernels
        _K = kernels
    return _K


_LAUNCHERS = None


def _launchers():
    """(substep, substep4, substep_clumps, substep4_clumps) through the lean launch path
    (taichi_dem.launch), made once per process."""
    global _LAUNCHERS
    if _LAUNCHERS is None:
        from . import kernels as K
        from .launch import Launcher

        _LAUNCHERS = (Launcher(K.substep), Launcher(K.substep4), Launcher(K.substep_clumps),
                      Launcher(K.substep4_clumps))
    return _LAUNCHERS


class Engine:
    """Stepping and rebuilds of a :class:`taichi_dem.Simulation` (its third base)."""

    @property
    def time(self) -> float:
        return self._t0 + self._steps * self._dt_cached if self._built else self._t0

    @property
    def steps_taken(self) -> int:
        return self._steps

    def _ensure(self):
        if not self._built:
            self._build()
        elif self._geo_dirty:
            self._pack_geometry()
            self._rebuild()

    def rebuild(self) -> None:
        """List every disc's neighbours and the wall table again now (a step does so by itself when
        a disc or a body has moved half the skin; the trajectory does not depend on when)."""
        self._ensure()
        self._rebuild()

    def _rebuild(self):
        """Full rebuild: linked cells, every disc's list and the wall table."""
        from . import kernels as K

        c = self._cur
        self._list_walls(lambda: K.rebuild(
            self._state[c], self._props, self._cells, self._nbr, self._hist, self._wnbr[0],
            self._whist[0], self._wnbr[1], self._whist[1], self._geo, self._iaux, self._wlist, self._cof_d,
            self._n, self._rolling, self._has_clumps, self._bonds))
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
            self.wall_table_growths += 1
        self._wnbr.reverse()
        self._whist.reverse()
        if self._wnbr[1].shape[0] < self._wnbr[0].shape[0]:   # both buffers keep the larger size
            self._alloc_wall_table(1, self._wnbr[0].shape[0])
        for rec in self._bodies:
            rec.pose_at_rebuild = (rec.pose[0], rec.pose[1], rec.pose[2])
        self._body_disp = 0.0
        if flags & L.ERRORS:
            self._raise(flags)

    def _flush_pose(self):
        """Write a pose still waiting for the next substep launch into geo with its own kernel."""
        p = self._pending_pose
        if p is not None:
            self._pending_pose = None
            _kernels().set_pose(self._geo, *p)

    def _raise(self, flags):
        aux = self._iaux.to_numpy()
        st = self._state[self._cur].to_numpy()
        msg = describe(flags, aux, st, domain=self._grid[0], max_overlap_fraction=self.max_overlap_fraction,
                       cell_capacity=self._cap, max_neighbours_user=self._maxn_user,
                       max_neighbours=self._maxn, max_segments_per_disc=self._maxs)
        raise DEMError(msg + f" at t={self.time:.6g} s (step {self._steps})")

    def step(self, n: int = 1) -> None:
        """Advance n time steps of size dt."""
        n = int(n)
        if n < 0:
            raise ValueError(f"step(n={n}): n must be >= 0")
        self._ensure()
        # the lists hold while every disc and body is within half the skin (module docstring)
        half = 0.5 * self._skin
        thr2 = half * half
        rolling = self._rolling
        energy = self.track_energy
        cmode = L.cohesion_mode(self.law)           # the bridges' or bonds' variant of the pair pass
        left = n
        while left > 0:
            if self._body_disp >= half:
                self._rebuild_walls()
            pose = self._pending_pose or NO_POSE
            self._pending_pose = None
            c = self._cur
            if self._has_clumps:       # the clump variant: one more parallel loop per substep
                kern = _launchers()[3 if left >= 4 else 2]
                ret = kern(self._state[c], self._state[1 - c], self._props, self._nbr, self._hist,
                           self._wnbr[0], self._whist[0], self._geo, self._iaux, self._eacc, self._tagacc,
                           self._ring, self._clump_d, self._cmem_d, self._n, thr2, rolling, energy, cmode, *pose)
            else:
                kern = _launchers()[1 if left >= 4 else 0]
                ret = kern(self._state[c], self._state[1 - c], self._props, self._nbr, self._hist,
                           self._wnbr[0], self._whist[0], self._geo, self._iaux, self._eacc, self._tagacc,
                           self._ring, self._n, thr2, rolling, energy, cmode, *pose)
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
        """Stop every disc and clump (v = 0, omega = 0); contact springs are kept.  For bed
        preparation."""
        self._ensure()
        _kernels().zero_velocities(self._state[self._cur], self._n)
        if self._has_clumps:
            _kernels().zero_clump_velocities(self._clump_d)

    def _reduce_wrench(self, about):
        """(n_tags, 3): fx, fy [N] and moment about ``about`` [N m] of the discs on each tag, from the
        per-tag sums the last substep accumulated inside its kernel (moment about the domain centre
        X, shifted on the host: M_p = M_X - (p - X) x F)."""
        self._ensure()
        acc = self._tagacc
        ox = float(about[0]) - self._centre[0]
        oy = float(about[1]) - self._centre[1]
        out = acc.copy()
        out[:, 2] -= ox * acc[:, 1] - oy * acc[:, 0]
        return out

    def _body_work(self, b):
        if not self.track_energy:
            raise RuntimeError("body work needs Simulation(track_energy=True)")
        self._ensure()
        return float(self._eacc.to_numpy()[self._n + b])


class Queries:
    """What a :class:`taichi_dem.Simulation` can be asked about its state (its fourth base): host
    copies, made on demand; none is needed to step."""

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

    def _clump_rows(self) -> np.ndarray:
        if not self._built or not self._has_clumps:
            return self._clump.copy()
        return np.asarray(self._clump_d.to_numpy(), dtype=np.float64)

    def clump_positions(self) -> np.ndarray:
        """Clump centres of mass (M, 2) [m]."""
        return self._clump_rows()[:, L.CX:L.CY + 1].copy()

    def clump_angles(self) -> np.ndarray:
        """Clump rotation angles (M,) [rad] from the template frame, counter-clockwise positive
        (not wrapped: the integrated angle)."""
        return self._clump_rows()[:, L.CA].copy()

    def clump_velocities(self) -> np.ndarray:
        """Clump centre-of-mass velocities (M, 2) [m/s]."""
        return self._clump_rows()[:, L.CVX:L.CVY + 1].copy()

    def clump_spins(self) -> np.ndarray:
        """Clump angular velocities (M,) [rad/s], counter-clockwise positive."""
        return self._clump_rows()[:, L.CW].copy()

    def clump_masses(self) -> np.ndarray:
        """Clump masses (M,) [kg]: density x area of the union of the members x thickness."""
        return self._clump[:, L.CM].copy()

    def clump_inertias(self) -> np.ndarray:
        """Clump moments of inertia about the centre of mass (M,) [kg m^2]: density x polar second
        moment of the union of the members x thickness."""
        return self._clump[:, L.CI].copy()

    def clump_of_disc(self) -> np.ndarray:
        """Per disc (N,) its clump's index, -1 for a free disc."""
        return self._cof.copy()

    def contact_force_magnitudes(self) -> np.ndarray:
        """Per disc, the sum over its contacts of the normal force |F_n| [N] in the last step
        (force-chain colouring, VTK output)."""
        return self._state_np()[:, L.SF].copy()

    def kinetic_energy(self) -> float:
        """Translational + rotational kinetic energy [J] of the free discs and the clumps (a clump
        as one rigid body, not its members)."""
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
                   self._geo, self._eacc, out, self._cof_d, self._clump_d, self._n, self._rolling,
                   self._has_clumps, self._bonds)
        e = self._eacc.to_numpy() if self.track_energy else None
        return dict(kinetic_J=float(out[0]), gravity_potential_J=float(out[1]), elastic_J=float(out[2]),
                    dissipated_J=float(out[3]),
                    body_work_J=[float(e[self._n + b.index]) if e is not None else 0.0 for b in self._bodies])

    def neighbour_pairs(self) -> np.ndarray:
        """(P, 2) pairs i < j in the current Verlet lists (for checks against brute force)."""
        self._ensure()
        nb = self._nbr.to_numpy()
        cnt = nb[:, 0]
        rows = np.repeat(np.arange(self._n), cnt)
        cols = np.concatenate([nb[i, 1:1 + cnt[i]] for i in range(self._n)]) if self._n else np.zeros(0, int)
        p = np.c_[rows, cols]
        return p[p[:, 0] < p[:, 1]]

    def _bond_flags(self):
        """(hist rows as (n, maxn, hw), the partner ids (n, maxn), the listed-slot mask)."""
        hw = L.hist_width(self._rolling, self._bonds)
        nb = self._nbr.to_numpy()
        h = self._hist.to_numpy().reshape(self._n, self._maxn, hw)
        listed = np.arange(self._maxn)[None, :] < nb[:, :1]
        return h, nb[:, 1:1 + self._maxn], listed

    def bond_contacts(self, max_gap_m: float = 0.0) -> int:
        """Bond every pair of discs touching now (gap <= max_gap_m [m]; two members of one clump are
        never a pair) with the law's contact bonds (``LinearSpringDashpot.bond_strength_N`` > 0):
        the bank's cementation, made once the bed has settled.  A bond breaks for good when its
        strength is exceeded (kernels._disc_pairs).  Returns the number of pairs bonded now."""
        if not self.law.bonds:
            raise ValueError("bond_contacts() needs a law with bond_strength_N > 0")
        if not (math.isfinite(max_gap_m) and 0.0 <= max_gap_m <= self.law.bond_break_gap_m):
            raise ValueError(f"max_gap_m={max_gap_m!r} must be in [0, bond_strength_N / k_n = "
                             f"{self.law.bond_break_gap_m!r}] (m): a wider bond would break at once")
        self._ensure()
        self._flush_pose()
        h, partner, listed = self._bond_flags()
        st = self._state_np()
        x, r = st[:, L.SX:L.SY + 1], st[:, L.SR]
        j = np.where(listed, partner, 0)
        gap = np.hypot(*(x[j] - x[:, None, :]).transpose(2, 0, 1)) - (r[:, None] + r[j])   # m
        new = listed & (gap <= max_gap_m)
        h[..., -1][new] = 1.0                       # both slots of a pair: each row bonds its own
        self._hist.from_numpy(np.ascontiguousarray(h.reshape(self._n, -1), dtype=self._np_real()))
        i = np.broadcast_to(np.arange(self._n)[:, None], new.shape)
        return int(np.count_nonzero(new & (j > i)))

    def bond_count(self) -> int:
        """Intact contact bonds now (each pair once; 0 for a law without bonds)."""
        if not self.law.bonds:
            return 0
        self._ensure()
        h, partner, listed = self._bond_flags()
        upper = partner > np.arange(self._n)[:, None]      # the lower id's slot holds a pair's state
        return int(np.count_nonzero(listed & upper & (h[..., -1] != 0.0)))

    def contact_pairs(self) -> np.ndarray:
        """(P, 2) pairs i < j of discs overlapping now, from the Verlet lists."""
        p = self.neighbour_pairs()
        x = self.positions()
        d = np.hypot(*(x[p[:, 0]] - x[p[:, 1]]).T)
        return p[d < self._r[p[:, 0]] + self._r[p[:, 1]]]

    @property
    def neighbour_slots(self) -> int:
        """Neighbour slots per disc row now (rows grow on demand when max_neighbours is None)."""
        self._ensure()
        return self._maxn

    @property
    def pair_block_size(self) -> int:
        """Discs per block of the substep's pair pass in use (``pair_block`` or the automatic one)."""
        self._ensure()
        return self._blk

    @property
    def wall_table_rows(self) -> int:
        """Rows the wall-contact table holds now (its capacity; grown on demand)."""
        self._ensure()
        return int(self._wnbr[0].shape[0])

    def wall_contacts(self) -> dict:
        """Every disc-segment contact of the last step, from the wall-contact table (rows in disc
        order, each disc's segments in slot order): arrays ``disc``, ``segment``, ``tag`` (global
        tag index, as ``tag_names`` lists them), ``force_N`` (P, 2) on the segment, ``point_m``
        (P, 2) the contact point.  Host copies, for diagnostics and checks."""
        self._ensure()
        self._flush_pose()
        rows = int(self._wlist.to_numpy()[0])
        discs = self._wlist.to_numpy()[1:1 + rows]
        wn = self._wnbr[0].to_numpy()[:rows]
        wh = np.asarray(self._whist[0].to_numpy()[:rows], dtype=np.float64)
        a, k = np.nonzero(np.arange(wn.shape[1] - 1)[None, :] < wn[:, :1])
        seg = wn[a, 1 + k]
        f = np.c_[wh[a, L.HS_W * k + 2], wh[a, L.HS_W * k + 3]]
        on = np.any(f != 0.0, axis=1)                 # listed, but not touching: no force
        iaux = self._iaux.to_numpy()
        tag = iaux[L.NFLAG + L.SEGI_W * seg + 1]
        p = np.c_[wh[a, L.HS_W * k + 4], wh[a, L.HS_W * k + 5]]
        return dict(disc=discs[a][on], segment=seg[on], tag=tag[on], force_N=f[on], point_m=p[on])

    @property
    def tag_names(self) -> list:
        """(body index, tag name) of every global tag index, in order."""
        return [(b, str(t)) for b, t in self._tags]

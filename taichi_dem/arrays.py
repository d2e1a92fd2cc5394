"""The engine's arrays: one allocation and packing of the device state, and the growth of its rows.

``_build`` moves the host-side scene (:mod:`taichi_dem.scene`) into packed Taichi ndarrays (layout in
:mod:`taichi_dem.layout`): two state buffers used in turn, the per-disc property, neighbour and
history rows, the linked cells, the wall-contact table (double-buffered, grown on demand), and the
packed parameters/geometry ``geo`` with the per-segment ints ``iaux``.  A restore (a load) fills
the same arrays from a save instead of listing neighbours.
"""
from __future__ import annotations

import math

import numpy as np

from . import layout as L
from .runtime import current, real_dtype

HEX_DENSITY = math.pi / (2.0 * math.sqrt(3.0))      # densest packing of equal discs in the plane


class Arrays:
    """Allocation and packing of a :class:`taichi_dem.Simulation`'s device arrays (its second base)."""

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
        self._centre = (float(0.5 * (dom[0, 0] + dom[1, 0])), float(0.5 * (dom[0, 1] + dom[1, 1])))
        # capacities from packing bounds (densest packing of the smallest discs), plus margin
        cap = int(self._cellcap_user or 0)          # discs per cell: no limit unless asked for
        self._rolling = self.law.rolling_friction > 0 or self.wall_law.rolling_friction > 0
        self._bonds = self.law.bonds                   # the history rows carry a bond flag
        if self._maxn_user:
            maxn = int(self._maxn_user)
        elif restore is not None:
            from .persistence import narrow_saved_rows

            maxn = narrow_saved_rows(restore, L.hist_width(self._rolling, self._bonds))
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
        member = self._cof >= 0
        props[member, L.PIM] = props[member, L.PII] = 0.0      # marks a member: its clump moves it
        state = np.zeros((n, L.STATE_W))
        state[:, L.SX:L.SY + 1] = self._x
        state[:, L.SVX:L.SVY + 1] = self._v
        state[:, L.SW] = self._w
        state[:, L.SR] = self._r
        state[:, L.SM] = self._state_mass()
        self._alloc_clumps()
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
        if restore is not None:
            rows = restore["wnbr"].shape[0]
        else:
            rows = self.wall_rows or self._wall_rows_estimate()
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
            K.mirror_history(self._nbr, self._hist, self._n, self._rolling, self._bonds)
        else:
            self._nbr.fill(0)
            self._hist.fill(0)
            self._rebuild()
        self._x = self._v = self._w = None       # the device holds the state from here on

    def _alloc_clumps(self) -> None:
        """The clump rows, member lists and each disc's clump on the device (one-row stand-ins
        without clumps: the disc-only kernels never read them); a load has put the saved rows
        into ``_clump``."""
        import taichi as ti

        self._has_clumps = self.n_clumps > 0
        rows = self._clump
        self._clump_d = ti.ndarray(real_dtype(), (max(self.n_clumps, 1), L.CLUMP_W))
        self._cmem_d = ti.ndarray(ti.i32, (max(self.n_clumps, 1), 1 + L.MAX_MEMBERS))
        self._cof_d = ti.ndarray(ti.i32, (self._n if self._has_clumps else 1,))
        if self._has_clumps:
            self._clump_d.from_numpy(np.ascontiguousarray(rows, dtype=self._np_real()))
            self._cmem_d.from_numpy(self._cmem.astype(np.int32))
            self._cof_d.from_numpy(self._cof.astype(np.int32))
        else:
            self._clump_d.fill(0)
            self._cmem_d.fill(0)
            self._cof_d.fill(-1)

    def _pair_block_size(self, n: int) -> int:
        """Discs per block of the substep's pair pass (kernels._substep): on the CPU about eight
        blocks per thread, so that the threads share the work evenly while few pairs cross a block
        (those are computed twice); 1 elsewhere (every pair computed by both discs, no serial
        order).  ``Simulation(pair_block=...)`` sets it."""
        import taichi as ti

        if self.pair_block is not None:
            return int(self.pair_block)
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
        geo[L.CRANGE] = self.law.cohesion_range_m      # disc-disc only (Scene refuses it on walls)
        geo[L.BOND_N] = self.law.bond_strength_N       # N, disc-disc only (likewise)
        geo[L.BOND_T] = self.law.bond_shear_N if self.law.bonds else 0.0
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
        if getattr(self, "_wlist", None) is not None:
            iaux[L.WALL_ROWS] = int(self._wlist.to_numpy()[0])   # the wall table listed so far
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
        # per tag (fx, fy, moment about the domain centre) of the last substep, written by the
        # substep kernel into this host array (kernels._sum_tags), read by Body.wrench_into
        old_sum = getattr(self, "_tagacc", None)
        self._tagacc = np.zeros((max(len(self._tags), 1), 3), dtype=np.float64)
        if old_sum is not None:
            self._tagacc[:old_sum.shape[0]] = old_sum
        self._geo_dirty = False
        self._pending_pose = None                    # the poses are in geo now

    def _grow_neighbour_rows(self, maxn: int):
        """Widen every disc's neighbour and history row to maxn slots, keeping their contents (a
        rebuild found a disc with more partners than the rows hold)."""
        from . import kernels as K

        nbr, hist = self._neighbour_rows(maxn)
        K.widen_rows(self._nbr, self._hist, nbr, hist, self._n, self._maxn, maxn, self._rolling, self._bonds)
        self._nbr, self._hist, self._maxn = nbr, hist, maxn
        K.set_geo(self._geo, L.MAXN, float(maxn))
        self.neighbour_row_growths += 1

    def _neighbour_rows(self, maxn: int):
        """Unfilled neighbour rows (n x (maxn + 2) ints) and history rows (n x hist_width * maxn)."""
        import taichi as ti

        return (ti.ndarray(ti.i32, (self._n, maxn + 2)),
                ti.ndarray(real_dtype(), (self._n, L.hist_width(self._rolling, self._bonds) * maxn)))

    def array_bytes(self) -> dict:
        """Bytes held by the engine's Taichi arrays, by array (state, props, neighbours, history,
        wall_table, cells, clumps, other) and ``total``; ``per_disc`` = total / N.  Excludes the Taichi
        runtime's own fixed allocation."""
        self._ensure()
        item = 8 if current()[1] == "f64" else 4

        def nb(a, size):
            return int(np.prod(a.shape)) * size

        out = dict(state=sum(nb(a, item) for a in self._state), props=nb(self._props, item),
                   neighbours=nb(self._nbr, 4), history=nb(self._hist, item),
                   wall_table=sum(nb(a, 4) for a in self._wnbr) + sum(nb(a, item) for a in self._whist),
                   cells=nb(self._cells, 4),
                   clumps=nb(self._clump_d, item) + nb(self._cmem_d, 4) + nb(self._cof_d, 4),
                   other=nb(self._wlist, 4) + nb(self._ring, item) + nb(self._eacc, item) + nb(self._geo, item)
                   + nb(self._iaux, 4))
        out["total"] = sum(out.values())
        out["per_disc"] = out["total"] / self._n
        return out

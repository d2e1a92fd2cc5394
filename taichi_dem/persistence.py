"""Persistence: save and load a whole Simulation (.npz), the lazy reading of a save, and the
upgrade of format-1 saves.

A save holds the model (as the constructor's arguments), the bodies and their poses, the time, and
every device array a continuation needs (state, reference positions, neighbour and history rows,
the wall table, energy and per-tag accumulators, the clump rows and members); a load rebuilds the
arrays from them without listing neighbours again, so a continued run is the uninterrupted one,
bit for bit.  Format 3 added the clumps; format-2 saves (no clumps) load as they are.
"""
from __future__ import annotations

import json
import os
import tempfile
import zipfile

import numpy as np

from . import layout as L
from .bodies import Body, BodyRecord, Wall
from .params import LinearSpringDashpot
from .runtime import current

FORMAT_VERSION = 3          # 2: wall-contact table apart from the per-disc history rows; 3: clumps
READS = (1, 2, 3)           # 1 is upgraded (_upgrade_v1); 2 is 3 without clumps


def narrow_saved_rows(data, hw: int) -> int:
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


class Persistence:
    """save / load of a :class:`taichi_dem.Simulation` (its last base)."""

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
                       radius_m=b.radius_m, static=b.static, pose=[float(v) for v in b.pose],
                       pose_at_rebuild=[float(v) for v in b.pose_at_rebuild]) for b in self._bodies]
        meta = dict(config=self._config(), bodies=bodies, tags=[[b, str(t)] for b, t in self._tags],
                    steps=self._steps, t0=self._t0, dt=self._dt_cached, body_disp=self._body_disp,
                    rebuilds=self.rebuilds, wall_rebuilds=self.wall_rebuilds,
                    neighbour_row_growths=self.neighbour_row_growths,
                    wall_table_growths=self.wall_table_growths, maxn=self._maxn,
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
                 ("tagacc", lambda: self._tagacc),
                 ("clump", lambda: self._clump_rows()), ("clump_members", lambda: self._cmem),
                 ("clump_of_disc", lambda: self._cof), ("clump_share", lambda: self._cshare)]
        path = os.fspath(path)
        folder = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp_", suffix=".npz")
        umask = os.umask(0o22)  # mkstemp gives 0600: give the file the umask's ordinary-file mode
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)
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
    def load(cls, path, *, pair_block: int | None = None) -> "Simulation":
        """Rebuild a Simulation saved by :meth:`save`; continuing it reproduces the run.  Walls and
        bodies come back (their handles via ``sim.walls`` and ``sim.bodies``); more may be added
        before the next step.  ``pair_block`` as for the constructor (not saved: it orders the force
        sums, never the physics, and suits the machine, not the state)."""
        with np.load(os.fspath(path), allow_pickle=False) as z:
            return cls._load_from(z, path, pair_block)

    @classmethod
    def _load_from(cls, z, path, pair_block=None) -> "Simulation":
        data = _LazyArrays(z)          # each array read from the file when the build needs it
        meta = json.loads(str(data["meta"]))
        cfg = meta["config"]
        if cfg.get("format_version") == 1:
            data = {k: z[k] for k in z.files}
            _upgrade_v1(data, meta)
        elif cfg.get("format_version") not in READS:
            raise ValueError(f"{path}: written in save format {cfg.get('format_version')}, this taichi_dem reads "
                             f"formats {', '.join(map(str, READS))}; regenerate the file (a coupled run's bed "
                             "cache does so by itself)")
        if current() is not None and cfg["precision"] != current()[1]:
            raise ValueError(f"{path} was written in {cfg['precision']}; this process runs {current()[1]}")
        sim = cls(law=LinearSpringDashpot(**cfg["law"]), gravity=tuple(cfg["gravity"]),
                  thickness_m=cfg["thickness_m"], dt=cfg["dt"], wall_law=LinearSpringDashpot(**cfg["wall_law"]),
                  domain=cfg["domain"], dt_fraction=cfg["dt_fraction"], skin=cfg["skin"],
                  max_overlap_fraction=cfg["max_overlap_fraction"], max_neighbours=cfg["max_neighbours"],
                  max_segments_per_disc=meta["maxs"], cell_capacity=cfg["cell_capacity"],
                  track_energy=cfg["track_energy"],
                  background_damping_per_s=cfg.get("background_damping_per_s", 0.0), pair_block=pair_block)
        st = data["state"]
        sim._x, sim._v, sim._w = st[:, :2], st[:, 2:4], st[:, 4]        # views; dropped after the build
        del st
        sim._r, sim._rho = data["radius"], data["density"]
        if data.get("clump") is not None:                  # format 3; earlier saves have no clumps
            sim._clump = np.asarray(data.pop("clump"), dtype=np.float64).reshape(-1, L.CLUMP_W)
            sim._cmem = data.pop("clump_members").reshape(-1, 1 + L.MAX_MEMBERS).astype(np.int64)
            sim._cof = data.pop("clump_of_disc").astype(np.int64)
            sim._cshare = data.pop("clump_share").astype(np.float64)
        else:
            sim._cof = np.full(sim._r.shape[0], -1, dtype=np.int64)
            sim._cshare = np.zeros(sim._r.shape[0])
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
        sim.wall_table_growths = int(meta.get("wall_table_growths", 0))
        data["maxn"] = int(meta["maxn"])
        sim._build(restore=data)       # it pops each saved array as it moves it to the device
        sim._dt_cached = float(meta["dt"])
        sim._body_disp = float(meta["body_disp"])
        sim._pack_geometry()
        sim._tagacc[:] = data["tagacc"]
        return sim

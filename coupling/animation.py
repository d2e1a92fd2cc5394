"""Off-screen GIF of the cut: discs, bucket, teeth and ropes, frame by frame (``cutting.gif``).

No display and no matplotlib in the loop: a coupled run has 15-60k discs, and a scatter plot of
that many markers per frame would cost more than the DEM step it records. Instead each frame is
rasterised with numpy straight into an 8-bit palette image:

- a fixed world -> pixel viewport (given, or chosen once from the first frame): pixel column
  ``(x - x_min) * s``, pixel row ``(y_max - y) * s`` with one scale ``s`` in px/m for both axes,
  so discs stay round (world frame: x toward the bucket, y up);
- every disc is stamped as the set of pixels within its radius of its centre pixel, one numpy
  scatter per radius class (no Python loop over discs); discs of 3 px radius or more get a
  darker rim so neighbours stay distinguishable;
- the disc colour is one of ``N_LEVELS`` levels of a matplotlib colormap (speed, contact force,
  whatever the caller passes), shown by a colour bar with its current range;
- bucket outline, teeth, ropes (clipped to the view) and the text line (simulated time, cutting
  force) are drawn with Pillow on the same palette image.

Because the palette is fixed and shared by all frames, the GIF stores the exact colours drawn (no
per-frame colour quantisation) and Pillow's encoder only has to LZW-compress indices. Rendering
runs in a background thread by default (numpy's scatter and Pillow's drawing do their bulk work in
C), so the run hands over copies of its arrays and goes on stepping; frames are kept as 8-bit index
images (width x height bytes each), in memory or zlib-compressed in a spool folder that survives a
kill (``spool_dir``, ``resume_at_s``), and ``close()`` waits for the last one, encodes them all and
writes the file atomically (temporary name, then ``os.replace``).

Measured on this 2-core VM (shared, so noisy), 60k discs of 0.035 m on a 30 m bed, 640 px wide:
about 6-7 ms CPU to render a frame and 1.6 ms to encode it; 9 + 4 ms at 1024 px; spooling adds
about 10 ms.
"""
from __future__ import annotations

import json
import math
import os
import queue
import tempfile
import textwrap
import threading
import time
import warnings
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

__all__ = ["GifRecorder", "Viewport", "clip_segment", "N_LEVELS"]

# ---- the fixed palette: 8 reserved colours, then colormap levels, then their darker rims ----
IDX_BACKGROUND = 0
IDX_TEXT = 1
IDX_BUCKET = 2
IDX_TEETH = 3
IDX_ROPE = 4
IDX_HEADER = 5
IDX_NAN = 6
IDX_FRAME = 7
N_RESERVED = 8
N_LEVELS = 124  # colormap levels; 8 + 2 * 124 = 256 palette entries
RIM_SHADE = 0.6  # rim colour = RIM_SHADE * fill colour
RIM_MIN_RADIUS_PX = 3.0

_RESERVED_RGB = [
    (255, 255, 255),  # background
    (0, 0, 0),  # text
    (30, 30, 30),  # bucket outline
    (220, 20, 60),  # teeth
    (150, 90, 30),  # ropes
    (236, 236, 236),  # header band and colour-bar panel
    (160, 160, 160),  # NaN values
    (120, 120, 120),  # frame border
]

HEADER_PX = 22
PANEL_PX = 84  # colour-bar panel width; frames narrower than PANEL_MIN_WIDTH_PX get none
PANEL_MIN_WIDTH_PX = 300


def _palette(cmap_name: str) -> np.ndarray:
    """(256, 3) uint8 palette: reserved colours, N_LEVELS colormap levels, then their rims."""
    from matplotlib import colormaps

    cmap = colormaps[cmap_name]
    levels = cmap(np.linspace(0.0, 1.0, N_LEVELS))[:, :3]
    fill = np.round(levels * 255.0)
    rim = np.round(levels * 255.0 * RIM_SHADE)
    pal = np.vstack([np.array(_RESERVED_RGB, dtype=float), fill, rim])
    assert pal.shape == (256, 3)
    return pal.astype(np.uint8)


@dataclass(frozen=True)
class Viewport:
    """World rectangle shown in the plot area, metres (x right, y up)."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float

    def __post_init__(self) -> None:
        vals = (self.x_min_m, self.x_max_m, self.y_min_m, self.y_max_m)
        if not all(math.isfinite(v) for v in vals):
            raise ValueError(f"viewport: all bounds must be finite, got {vals}")
        if not (self.x_max_m > self.x_min_m and self.y_max_m > self.y_min_m):
            raise ValueError(
                f"viewport: need x_max_m > x_min_m and y_max_m > y_min_m, got {vals}"
            )

    @staticmethod
    def around(points: np.ndarray, margin_frac: float = 0.05, headroom_m: float = 0.0) -> "Viewport":
        """Bounding box of world points (K, 2), grown by a fraction of its size on each side and
        by ``headroom_m`` above (room for the bucket to rise out of the bed)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        p = p[np.all(np.isfinite(p), axis=1)]
        if len(p) == 0:
            raise ValueError("viewport: no finite point to frame")
        lo, hi = p.min(axis=0), p.max(axis=0)
        size = np.maximum(hi - lo, 1e-3)
        pad = margin_frac * float(max(size))
        return Viewport(lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad + headroom_m)


def clip_segment(p0, p1, vp: Viewport):
    """Liang-Barsky clipping of the segment p0-p1 to the viewport rectangle.

    Returns the clipped (q0, q1) world points, or None when the segment misses the rectangle.
    """
    x0, y0 = float(p0[0]), float(p0[1])
    dx, dy = float(p1[0]) - x0, float(p1[1]) - y0
    t0, t1 = 0.0, 1.0
    for p, q in (
        (-dx, x0 - vp.x_min_m),
        (dx, vp.x_max_m - x0),
        (-dy, y0 - vp.y_min_m),
        (dy, vp.y_max_m - y0),
    ):
        if p == 0.0:
            if q < 0.0:
                return None  # parallel to this edge and outside it
            continue
        r = q / p
        if p < 0.0:
            t0 = max(t0, r)
        else:
            t1 = min(t1, r)
        if t0 > t1:
            return None
    return (x0 + t0 * dx, y0 + t0 * dy), (x0 + t1 * dx, y0 + t1 * dy)


def _stamp_offsets(radius_px: float):
    """Integer pixel offsets (dy, dx) within radius_px of the centre pixel, and a rim flag."""
    R = int(math.floor(radius_px))
    dy, dx = np.mgrid[-R : R + 1, -R : R + 1]
    d2 = dx * dx + dy * dy
    inside = d2 <= radius_px * radius_px
    dy, dx, d2 = dy[inside], dx[inside], d2[inside]
    if radius_px >= RIM_MIN_RADIUS_PX:
        rim = d2 > (radius_px - 1.0) ** 2
    else:
        rim = np.zeros(dx.shape, dtype=bool)
    return dy.astype(np.int64), dx.astype(np.int64), rim


class _Layout:
    """Pixel geometry of a frame: header band, plot area, colour-bar panel."""

    def __init__(self, vp: Viewport, width_px: int):
        self.vp = vp
        self.panel_w = PANEL_PX if width_px >= PANEL_MIN_WIDTH_PX else 0
        self.plot_w = width_px - self.panel_w
        self.scale_px_per_m = self.plot_w / (vp.x_max_m - vp.x_min_m)
        self.plot_h = max(48, int(math.ceil((vp.y_max_m - vp.y_min_m) * self.scale_px_per_m)))
        self.width = width_px
        self.height = HEADER_PX + self.plot_h

    def to_px(self, pts: np.ndarray) -> np.ndarray:
        """World points (K, 2) -> float pixel coordinates (col, row) in the plot area."""
        p = np.asarray(pts, dtype=float).reshape(-1, 2)
        s = self.scale_px_per_m
        return np.column_stack([(p[:, 0] - self.vp.x_min_m) * s, (self.vp.y_max_m - p[:, 1]) * s])


def _format_force(f_N: float) -> str:
    if not math.isfinite(f_N):
        return "n/a"
    if abs(f_N) >= 1e6:
        return f"{f_N / 1e6:.2f} MN"
    if abs(f_N) >= 1e3:
        return f"{f_N / 1e3:.1f} kN"
    return f"{f_N:.0f} N"


class _FrameStore:
    """Rendered frames in time order: in memory, or spooled to a folder so a killed run can resume.

    Spooled frames are zlib-compressed index images ``frame_<seq>.z`` plus ``meta.json`` (frame
    size, viewport, every_s, and per frame its sequence number, time and colour range), each
    written to a temporary name and moved into place; a frame file that ``meta.json`` does not
    list (a kill between the two writes) is deleted on resume.
    """

    META = "meta.json"

    def __init__(self, spool_dir, resume_at_s: float | None, width_px: int):
        self.dir = Path(spool_dir) if spool_dir is not None else None
        self.width_px = width_px
        self._mem: list[np.ndarray] = []
        self.entries: list[list] = []  # [seq, t_s, vmin, vmax] per kept frame, time order
        self.seq_next = 0
        self.shape: tuple[int, int] | None = None
        self.viewport: list[float] | None = None
        self.every_s: float | None = None
        self.restored = False
        if self.dir is None:
            return
        self.dir.mkdir(parents=True, exist_ok=True)
        meta = self._read_meta()
        if resume_at_s is None or meta is None:
            self._unlink_except(set())
            return
        if int(meta["width_px"]) != width_px:
            raise ValueError(
                f"width_px: the spooled frames in {self.dir} were drawn {meta['width_px']} px wide, "
                f"got {width_px}; resume with the same value"
            )
        tol = 1e-9 * max(1.0, abs(resume_at_s))
        self.entries = [e for e in meta["frames"] if float(e[1]) <= resume_at_s + tol]
        self.seq_next = int(meta["seq_next"])
        self.shape = tuple(meta["shape"]) if meta.get("shape") else None
        self.viewport = meta.get("viewport")
        self.every_s = meta.get("every_s")
        self.restored = True
        self._write_meta()
        self._unlink_except({self._name(e[0]) for e in self.entries})

    def __len__(self) -> int:
        return len(self.entries)

    @staticmethod
    def _name(seq: int) -> str:
        return f"frame_{int(seq):07d}.z"

    def _read_meta(self):
        try:
            with open(self.dir / self.META, encoding="utf-8") as fh:
                return json.load(fh)
        except (FileNotFoundError, ValueError):
            return None

    def _atomic_bytes(self, name: str, data: bytes) -> None:
        fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=self.dir)
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.replace(tmp, self.dir / name)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)

    def _write_meta(self) -> None:
        meta = {
            "width_px": self.width_px, "shape": list(self.shape) if self.shape else None,
            "viewport": self.viewport, "every_s": self.every_s, "seq_next": self.seq_next,
            "frames": self.entries,
        }
        self._atomic_bytes(self.META, json.dumps(meta).encode())

    def _unlink_except(self, keep: set[str]) -> None:
        for f in self.dir.glob("frame_*.z"):
            if f.name not in keep:
                f.unlink()
        for f in self.dir.glob(".*"):  # temporaries of a killed write
            f.unlink()

    def append(self, frame: np.ndarray, t_s: float, vrange: tuple[float, float]) -> None:
        self.shape = frame.shape
        entry = [self.seq_next, float(t_s), float(vrange[0]), float(vrange[1])]
        if self.dir is not None:
            self._atomic_bytes(self._name(self.seq_next), zlib.compress(frame.tobytes(), 1))
        else:
            self._mem.append(frame)
        self.entries.append(entry)
        self.seq_next += 1
        if self.dir is not None:
            self._write_meta()

    def decimate(self, every_s: float) -> None:
        """Keep every other frame (the first, third, ...)."""
        dropped = self.entries[1::2]
        self.entries = self.entries[::2]
        self._mem = self._mem[::2]
        self.every_s = every_s
        if self.dir is not None:
            self._write_meta()  # first the list, then the files it no longer names
            for e in dropped:
                (self.dir / self._name(e[0])).unlink(missing_ok=True)

    def frames(self):
        if self.dir is None:
            yield from self._mem
            return
        h, w = self.shape
        for e in self.entries:
            raw = zlib.decompress((self.dir / self._name(e[0])).read_bytes())
            yield np.frombuffer(raw, dtype=np.uint8).reshape(h, w)

    def discard(self) -> None:
        """Forget every frame (after the GIF is written)."""
        self._mem.clear()
        self.entries = []
        if self.dir is not None:
            self._unlink_except(set())
            (self.dir / self.META).unlink(missing_ok=True)
            try:
                self.dir.rmdir()            # the spool folder itself, when nothing else is in it
            except OSError:
                pass


class GifRecorder:
    """Collects frames of the cut and writes them to an animated GIF on ``close()``.

    path: output file (``cutting.gif``); fps: playback frames per second; every_s: simulated
    seconds between frames (``add_frame`` calls in between are skipped; 0 keeps every call);
    width_px: frame width including the colour bar. Keyword options: ``viewport`` (a Viewport
    or (x_min, x_max, y_min, y_max) in m; default: the first frame's discs and bucket plus
    margins), ``colour_range`` (fixed (vmin, vmax); default: from 0, or the lowest value if
    negative, up to the running maximum of each frame's 99th percentile), ``cmap`` (a matplotlib
    colormap name), ``threaded`` (render in a background thread, default True), ``max_frames``
    (memory bound: frames are kept as width x height bytes until ``close()``; on reaching it,
    every other frame is dropped and every_s doubled, with a RuntimeWarning), ``spool_dir`` (keep
    the rendered frames on disk there instead of in memory, e.g. ``checkpoint/gif``) and
    ``resume_at_s`` (with spool_dir: continue a killed run from its checkpoint time, keeping the
    spooled frames up to it, so a resumed run writes the same GIF as an uninterrupted one;
    without it an existing spool is cleared). The spool is deleted once the GIF is written.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        fps: float = 20.0,
        every_s: float = 0.05,
        width_px: int = 640,
        *,
        viewport: Viewport | Sequence[float] | None = None,
        colour_range: tuple[float, float] | None = None,
        cmap: str = "viridis",
        threaded: bool = True,
        max_queue: int = 3,
        max_frames: int = 1000,
        headroom_m: float | None = None,
        spool_dir: str | os.PathLike | None = None,
        resume_at_s: float | None = None,
    ):
        if not (math.isfinite(fps) and 0.0 < fps <= 100.0):
            raise ValueError(f"fps: must be in (0, 100], got {fps!r}")
        if not (math.isfinite(every_s) and every_s >= 0.0):
            raise ValueError(f"every_s: must be >= 0 s, got {every_s!r}")
        if not (isinstance(width_px, (int, np.integer)) and 64 <= width_px <= 4096):
            raise ValueError(f"width_px: must be an integer in [64, 4096], got {width_px!r}")
        if colour_range is not None:
            lo, hi = (float(v) for v in colour_range)
            if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
                raise ValueError(f"colour_range: need finite vmin < vmax, got {colour_range!r}")
            colour_range = (lo, hi)
        if viewport is not None and not isinstance(viewport, Viewport):
            viewport = Viewport(*(float(v) for v in viewport))
        self.path = Path(path)
        self.fps = float(fps)
        self.every_s = float(every_s)
        self.width_px = int(width_px)
        self._palette = _palette(cmap)  # raises KeyError for an unknown colormap name
        self._fixed_range = colour_range
        self._vrange: list[float] | None = None
        self._viewport = viewport
        self._headroom_m = headroom_m
        self._layout: _Layout | None = None
        self._font = None
        self._small_font = None
        self._next_t: float | None = None
        self._store = _FrameStore(spool_dir, resume_at_s, int(width_px))
        self._n_accepted = 0
        if not (isinstance(max_frames, (int, np.integer)) and max_frames >= 2 and max_frames % 2 == 0):
            raise ValueError(f"max_frames: must be an even integer >= 2, got {max_frames!r}")
        self.max_frames = int(max_frames)
        self._n_rendered = 0
        self._closed = False
        self._warned_decimation = False
        self._written = False
        self._error: BaseException | None = None
        self.render_s_total = 0.0  # wall time spent rasterising and drawing (worker side)
        self.render_cpu_s_total = 0.0  # CPU time of the same (robust to a loaded machine)
        self.caller_s_total = 0.0  # time add_frame held the caller (copies, queue waits)
        self.encode_s = 0.0
        self.encode_cpu_s = 0.0
        self._last_range = (0.0, 1.0)
        if self._store.restored:  # continue a killed run from its spooled frames
            st = self._store
            if st.viewport is not None:
                self._viewport = Viewport(*st.viewport)
            if st.every_s is not None:
                self.every_s = float(st.every_s)
            self._n_accepted = len(st)
            if st.entries:
                # replay the frame clock over the kept frames, so the next frame falls on the same
                # grid t_first + k every_s as in an uninterrupted run (not last frame + every_s)
                for e in st.entries:
                    self._advance_clock(float(e[1]))
                if self._fixed_range is None:
                    self._vrange = [float(st.entries[-1][2]), float(st.entries[-1][3])]
        self._queue: queue.Queue | None = None
        self._thread: threading.Thread | None = None
        if threaded:
            self._queue = queue.Queue(maxsize=max(1, int(max_queue)))
            self._thread = threading.Thread(target=self._worker, name="GifRecorder", daemon=True)
            self._thread.start()

    # ------------------------------------------------------------------ public
    @property
    def n_frames(self) -> int:
        """Frames accepted so far (rendered or queued)."""
        return self._n_accepted

    @property
    def ms_per_frame(self) -> float:
        """Mean rendering cost per frame, ms (worker side, excluding the final encode)."""
        done = self._n_rendered
        return 1e3 * self.render_s_total / done if done else float("nan")

    def want_frame(self, t_s: float) -> bool:
        """True when a frame at simulated time t_s would be kept (lets a caller skip copying
        arrays off the device when no frame is due)."""
        # a small tolerance, so that a caller scheduling on the same grid is never a hair early
        return self._next_t is None or t_s >= self._next_t - (1e-3 * self.every_s + 1e-12)

    def add_frame(
        self,
        t_s: float,
        positions: np.ndarray,
        radii: np.ndarray,
        colour_values: np.ndarray,
        colour_label: str,
        bucket_polygon_world: np.ndarray,
        teeth_polygon_world: np.ndarray | None = None,
        rope_lines: Sequence = (),
        cutting_force_N: float = float("nan"),
    ) -> bool:
        """Record a frame at simulated time t_s if one is due; returns whether it was kept.

        positions (N, 2) m, radii (N,) m, colour_values (N,) in the unit named by colour_label,
        bucket_polygon_world (M, 2) m, teeth_polygon_world (K, 2) m or None, rope_lines a list
        of (p0, p1) world points, cutting_force_N the current teeth force magnitude, N.
        """
        if self._closed:
            raise RuntimeError("GifRecorder.add_frame: recorder is closed")
        self._raise_worker_error()
        if not self.want_frame(t_s):
            return False
        t_enter = time.perf_counter()
        pos = np.array(positions, dtype=np.float64, copy=True)
        n = pos.shape[0] if pos.ndim == 2 else -1
        if pos.ndim != 2 or pos.shape[1] != 2:
            raise ValueError(f"positions: expected shape (N, 2), got {pos.shape}")
        rad = np.array(radii, dtype=np.float64, copy=True).reshape(-1)
        val = np.array(colour_values, dtype=np.float64, copy=True).reshape(-1)
        if rad.shape[0] != n or val.shape[0] != n:
            raise ValueError(
                f"radii and colour_values: expected {n} values each (one per disc), "
                f"got {rad.shape[0]} and {val.shape[0]}"
            )
        bucket = np.array(bucket_polygon_world, dtype=np.float64, copy=True).reshape(-1, 2)
        teeth = (
            None
            if teeth_polygon_world is None
            else np.array(teeth_polygon_world, dtype=np.float64, copy=True).reshape(-1, 2)
        )
        ropes = [
            (np.asarray(p0, dtype=float).reshape(2).copy(), np.asarray(p1, dtype=float).reshape(2).copy())
            for p0, p1 in rope_lines
        ]
        if self._layout is None:
            self._layout = _Layout(self._choose_viewport(pos, rad, bucket), self.width_px)
            vp = self._layout.vp
            self._store.viewport = [vp.x_min_m, vp.x_max_m, vp.y_min_m, vp.y_max_m]
            if self._store.every_s is None:
                self._store.every_s = self.every_s
        job = (float(t_s), pos, rad, val, str(colour_label), bucket, teeth, ropes, float(cutting_force_N))
        self._advance_clock(float(t_s))
        self._n_accepted += 1
        self._submit(job)
        if self._n_accepted >= self.max_frames:
            # memory bound: keep every other frame and halve the frame rate in simulated time.
            # The frames sit on the grid t_first + k every_s and max_frames is even, so the
            # next frame time already lies on the doubled grid.
            self._n_accepted //= 2
            self.every_s *= 2.0
            self._submit(("decimate", self.every_s))
            if not self._warned_decimation:
                warnings.warn(
                    f"GifRecorder: more than max_frames = {self.max_frames} frames; keeping every "
                    f"other one, every_s is now {self.every_s:g} s",
                    RuntimeWarning,
                    stacklevel=2,
                )
                self._warned_decimation = True
        self.caller_s_total += time.perf_counter() - t_enter
        return True

    def flush(self) -> None:
        """Wait until every accepted frame is rendered and stored. Call it before writing a
        checkpoint, so that a spool holds every frame up to the checkpoint time."""
        if self._queue is not None and self._thread is not None and self._thread.is_alive():
            self._queue.join()
        self._raise_worker_error()

    def close(self) -> Path | None:
        """Finish rendering, write the GIF atomically and return its path (None: no frame)."""
        if self._closed:
            return self.path if self._written else None
        self._closed = True
        self._stop_worker()
        self._raise_worker_error()
        if not len(self._store):
            return None
        t0, c0 = time.perf_counter(), time.thread_time()
        self._encode()
        self.encode_s = time.perf_counter() - t0
        self.encode_cpu_s = time.thread_time() - c0
        self._store.discard()
        self._written = True
        return self.path

    def __enter__(self) -> "GifRecorder":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:  # do not write a GIF of a failed run; stop the worker quietly
            self._closed = True
            self._stop_worker()

    # ------------------------------------------------------------------ internals
    def _advance_clock(self, t_s: float) -> None:
        if self.every_s <= 0.0:
            self._next_t = t_s
            return
        if self._next_t is None:
            self._next_t = t_s
        # next frame on the grid t_first + k * every_s strictly after t_s
        k = math.floor((t_s - self._next_t) / self.every_s + 1e-9) + 1
        self._next_t += max(k, 1) * self.every_s

    def _choose_viewport(self, pos, rad, bucket) -> Viewport:
        if self._viewport is not None:
            return self._viewport
        finite = np.all(np.isfinite(pos), axis=1)
        r = float(np.max(rad[finite])) if np.any(finite) else 0.0
        pts = [pos[finite] + r, pos[finite] - r]
        bucket = bucket[np.all(np.isfinite(bucket), axis=1)]
        if len(bucket):
            pts.append(bucket)
        allp = np.vstack(pts)
        if self._headroom_m is not None:
            head = float(self._headroom_m)
        else:  # room above for the bucket to lift its load: one bucket height, at least
            head = float(np.ptp(bucket[:, 1])) if len(bucket) else 0.0
        return Viewport.around(allp, margin_frac=0.04, headroom_m=head)

    def _worker(self) -> None:
        while True:
            job = self._queue.get()
            try:
                if job is None:
                    return
                if self._error is not None:
                    continue  # drain after a failure; the error is raised in the caller
                try:
                    self._render_and_keep(job)
                except BaseException as exc:  # handed to the caller on its next call
                    self._error = exc
            finally:
                self._queue.task_done()

    def _raise_worker_error(self) -> None:
        if self._error is not None:
            err, self._error = self._error, None
            self._closed = True
            self._stop_worker()
            raise RuntimeError(f"GifRecorder: rendering a frame failed: {err!r}") from err

    def _stop_worker(self) -> None:
        if self._thread is not None and self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()

    def _submit(self, job) -> None:
        if self._queue is not None:
            self._queue.put(job)
        else:
            self._render_and_keep(job)

    def _render_and_keep(self, job) -> None:
        if job[0] == "decimate":  # in order with the frames
            self._store.decimate(job[1])
            return
        t0, c0 = time.perf_counter(), time.thread_time()
        frame = self._render(*job)
        self._store.append(frame, job[0], self._last_range)
        self._n_rendered += 1
        self.render_s_total += time.perf_counter() - t0
        self.render_cpu_s_total += time.thread_time() - c0

    def _colour_scale(self, val: np.ndarray) -> tuple[float, float]:
        if self._fixed_range is not None:
            return self._fixed_range
        fin = val[np.isfinite(val)]
        if len(fin) == 0:
            return tuple(self._vrange) if self._vrange else (0.0, 1.0)
        lo = 0.0 if fin.min() >= 0.0 else float(np.percentile(fin, 1.0))
        hi = float(np.percentile(fin, 99.0))
        if self._vrange is None:
            self._vrange = [lo, hi]
        else:
            self._vrange[0] = min(self._vrange[0], lo)
            self._vrange[1] = max(self._vrange[1], hi)
        lo, hi = self._vrange
        if not hi > lo:
            hi = lo + max(abs(lo), 1.0) * 1e-6 if hi == lo else lo + 1.0
            self._vrange[1] = max(self._vrange[1], hi)
        return lo, hi

    def _disc_indices(self, val: np.ndarray, lo: float, hi: float) -> np.ndarray:
        """Palette index of each disc's fill colour; the rim index is this + N_LEVELS."""
        with np.errstate(invalid="ignore"):
            level = np.rint((val - lo) / (hi - lo) * (N_LEVELS - 1))
        idx = np.full(val.shape, IDX_NAN, dtype=np.uint8)
        ok = np.isfinite(level)
        idx[ok] = N_RESERVED + np.clip(level[ok], 0, N_LEVELS - 1).astype(np.uint8)
        return idx

    def _raster_discs(self, plot: np.ndarray, pos, rad, idx) -> None:
        """Stamp discs into the plot-area index image, largest radius class first.

        The stamps go into a buffer padded by 2 R_max + 1 pixels on every side, so no stamp
        needs a bounds test; a disc is kept when its centre lies within R_max + 1 pixels of the
        view (any disc that can touch it), and the buffer is cropped to the view at the end.
        """
        lay = self._layout
        h, w = plot.shape
        px = lay.to_px(pos)
        ok = np.all(np.isfinite(px), axis=1) & np.isfinite(rad)
        if not np.any(ok):
            return
        r_px = rad * lay.scale_px_per_m
        # radius classes in half-pixel steps; a disc smaller than a pixel still gets one pixel
        r_cls = np.maximum(np.rint(r_px * 2.0) / 2.0, 0.5)
        r_max = int(math.floor(float(np.max(r_cls[ok]))))
        pad = 2 * r_max + 1
        wp = w + 2 * pad
        with np.errstate(invalid="ignore"):
            ci = np.rint(np.where(ok, px[:, 0], -1e9)).astype(np.int64)
            ri = np.rint(np.where(ok, px[:, 1], -1e9)).astype(np.int64)
        ok &= (ci >= -(r_max + 1)) & (ci <= w + r_max) & (ri >= -(r_max + 1)) & (ri <= h + r_max)
        buf = np.full((h + 2 * pad, wp), IDX_BACKGROUND, dtype=np.uint8)
        flat = buf.reshape(-1)
        lin = (ri + pad) * wp + (ci + pad)  # linear index of each centre pixel in the buffer
        rim_step = np.where(idx >= N_RESERVED, N_LEVELS, 0).astype(np.uint8)
        classes = np.unique(r_cls[ok])[::-1]
        for rc in classes:
            sel = np.flatnonzero(ok & (r_cls == rc)) if len(classes) > 1 else np.flatnonzero(ok)
            dy, dx, rim = _stamp_offsets(float(rc))
            off = dy * wp + dx
            chunk = max(1, 4_000_000 // len(off))
            for s in range(0, len(sel), chunk):
                d = sel[s : s + chunk]
                target = lin[d, None] + off[None, :]
                if rim.any():
                    col = idx[d, None] + rim_step[d, None] * rim[None, :].astype(np.uint8)
                else:
                    col = np.broadcast_to(idx[d, None], target.shape)
                flat[target] = col
        plot[:, :] = buf[pad : pad + h, pad : pad + w]

    def _fonts(self):
        if self._font is None:
            from PIL import ImageFont

            try:
                self._font = ImageFont.load_default(size=13)
                self._small_font = ImageFont.load_default(size=11)
            except TypeError:  # Pillow without scalable default font
                self._font = self._small_font = ImageFont.load_default()
        return self._font, self._small_font

    def _render(self, t_s, pos, rad, val, label, bucket, teeth, ropes, f_cut_N) -> np.ndarray:
        from PIL import Image, ImageDraw

        lay = self._layout
        lo, hi = self._colour_scale(val)
        self._last_range = (lo, hi)
        plot = np.full((lay.plot_h, lay.plot_w), IDX_BACKGROUND, dtype=np.uint8)
        if len(pos):
            self._raster_discs(plot, pos, rad, self._disc_indices(val, lo, hi))

        # vector overlays on the plot area only: Pillow clips them to its bounds
        pim = Image.fromarray(plot)
        draw = ImageDraw.Draw(pim)
        draw.fontmode = "1"  # no anti-aliasing: every pixel must stay a palette index
        for p0, p1 in ropes:
            if not (np.all(np.isfinite(p0)) and np.all(np.isfinite(p1))):
                continue
            seg = clip_segment(p0, p1, lay.vp)
            if seg is not None:
                q = lay.to_px(np.array(seg))
                draw.line([tuple(q[0]), tuple(q[1])], fill=IDX_ROPE, width=2)
        bucket = bucket[np.all(np.isfinite(bucket), axis=1)]
        if teeth is not None:
            teeth = teeth[np.all(np.isfinite(teeth), axis=1)]
        if len(bucket) >= 2:
            q = [tuple(p) for p in lay.to_px(bucket)]
            draw.line(q + [q[0]], fill=IDX_BUCKET, width=2, joint="curve")
        if teeth is not None and len(teeth) >= 2:
            q = [tuple(p) for p in lay.to_px(teeth)]
            if len(q) >= 3:
                draw.polygon(q, fill=IDX_TEETH, outline=IDX_TEETH)
            else:
                draw.line(q, fill=IDX_TEETH, width=3)

        canvas = Image.new("L", (lay.width, lay.height), IDX_HEADER)
        canvas.paste(pim, (0, HEADER_PX))
        cd = ImageDraw.Draw(canvas)
        cd.fontmode = "1"  # no anti-aliasing: every pixel must stay a palette index
        font, small = self._fonts()
        cd.rectangle([0, HEADER_PX, lay.plot_w - 1, lay.height - 1], outline=IDX_FRAME)
        cd.text(
            (6, 4),
            f"t = {t_s:7.3f} s    cutting force = {_format_force(f_cut_N)}",
            fill=IDX_TEXT,
            font=font,
        )
        if lay.panel_w == 0:
            return np.array(canvas, dtype=np.uint8)
        # colour bar: levels from vmax (top) to vmin (bottom), with its range and label
        x0, x1 = lay.plot_w + 10, lay.plot_w + 24
        y0, y1 = HEADER_PX + 20, lay.height - 18
        arr = np.array(canvas, dtype=np.uint8)
        if y1 > y0:
            rows = np.arange(y0, y1)
            lev = np.rint((y1 - 1 - rows) / max(y1 - 1 - y0, 1) * (N_LEVELS - 1)).astype(np.int64)
            arr[y0:y1, x0:x1] = (N_RESERVED + lev)[:, None].astype(np.uint8)
        canvas = Image.fromarray(arr)
        cd = ImageDraw.Draw(canvas)
        cd.fontmode = "1"  # no anti-aliasing: every pixel must stay a palette index
        cd.rectangle([x0 - 1, y0 - 1, x1, y1], outline=IDX_FRAME)
        cd.text((x1 + 3, y0 - 6), f"{hi:.3g}", fill=IDX_TEXT, font=small)
        cd.text((x1 + 3, (y0 + y1) // 2 - 6), f"{0.5 * (lo + hi):.3g}", fill=IDX_TEXT, font=small)
        cd.text((x1 + 3, y1 - 8), f"{lo:.3g}", fill=IDX_TEXT, font=small)
        for k, line in enumerate(textwrap.wrap(label, 13)[:2]):  # e.g. "contact force" / "(kN)"
            cd.text((lay.plot_w + 4, 3 + 12 * k), line, fill=IDX_TEXT, font=small)
        return np.asarray(canvas, dtype=np.uint8).copy()

    def _encode(self) -> None:
        from PIL import Image

        pal = self._palette.reshape(-1).tolist()
        images = []
        for fr in self._store.frames():
            im = Image.frombytes("P", (fr.shape[1], fr.shape[0]), fr.tobytes())
            im.putpalette(pal)
            images.append(im)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=".gif", dir=self.path.parent)
        os.close(fd)
        try:
            images[0].save(
                tmp,
                format="GIF",
                save_all=True,
                append_images=images[1:],
                duration=int(round(1000.0 / self.fps)),
                loop=0,
                optimize=False,
                disposal=1,
            )
            os.replace(tmp, self.path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)

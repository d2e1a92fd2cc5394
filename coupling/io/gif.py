"""The GIF of the cut (``cutting.gif``), rendered from frames saved in the run folder.

During a run, ``FrameWriter.add`` saves each GIF frame's data atomically into
``RUN_DIR/gif_frames/``: ``frame_NNNNNN.npz`` holds the simulated time ``t_s``, the disc centres
``x_m`` (float32, (N, 2), world frame: x toward the bucket, y up), the colour field ``colour``
(float32, (N,)) and its label ``colour_label``, the bucket outline ``bucket_world_m`` and teeth
``teeth_world_m`` (world-frame polygons, m), the rope lines ``ropes_world_m`` ((R, 2, 2), m) and
the teeth force magnitude ``cutting_force_N``, and, where the front end says so, which ropes are
slack ``rope_slack`` ((R,) bool, drawn grey and dashed), the operating phase ``phase`` and the bucket
pitch ``pitch_rad``; ``static.npz`` holds the disc radii ``radius_m``
once, and ``meta.json`` the run's ``fps`` and ``width_px``. Nothing is drawn in the loop.

``render_gif`` draws the frames with Pillow's ``ImageDraw`` (one ellipse per disc, in a fixed
palette shared by all frames, so the GIF stores the colours drawn and the encoder only compresses
indices) and writes the GIF atomically. It runs at the end of a run and from the command line for
any run that saved frames: ``python -m coupling.gif RUN_DIR [--fps N] [--width-px N] [--out PATH]``.

A resumed run drops the frames saved after its checkpoint time and saves them again, so the frames
of a killed and resumed run are those of an uninterrupted one.

Viewport: the first frame's discs (grown by the largest radius) and the bucket in every frame
(a hoisted or carried bucket stays in view), 4 % margins, and one bucket height of headroom above; one scale (px/m) on both axes, so discs stay round. Colour
scale: from 0 (or the 1st percentile if negative) to the running maximum of each frame's 99th
percentile, over the frames in time order.
"""
from __future__ import annotations

import json
import math
import shutil
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coupling.io.files import atomic_file, atomic_savez, atomic_write_json

__all__ = ["FRAMES_DIR", "FrameWriter", "Layout", "RenderResult", "frame_paths", "load_frame",
           "palette", "render_gif", "colour_index", "N_LEVELS", "N_RESERVED", "GIF_NAME"]

FRAMES_DIR = "gif_frames"
GIF_NAME = "cutting.gif"
STATIC = "static.npz"
META = "meta.json"

# ---- the fixed palette: reserved colours, then colormap levels, then their darker rims ----
IDX_BACKGROUND, IDX_TEXT, IDX_BUCKET, IDX_TEETH, IDX_ROPE, IDX_HEADER, IDX_NAN, IDX_FRAME = range(8)
N_RESERVED = 8
N_LEVELS = 124                  # 8 + 2 * 124 = 256 palette entries
RIM_SHADE = 0.6                 # rim colour = RIM_SHADE * fill colour
RIM_MIN_RADIUS_PX = 3.0         # smaller discs get no rim
_RESERVED_RGB = [(255, 255, 255), (0, 0, 0), (30, 30, 30), (220, 20, 60), (150, 90, 30),
                 (236, 236, 236), (160, 160, 160), (120, 120, 120)]
HEADER_PX = 22
PANEL_PX = 84                   # colour-bar panel; frames narrower than PANEL_MIN_WIDTH_PX get none
PANEL_MIN_WIDTH_PX = 300


# ================================================================ saving frames (in the run loop)
def frame_paths(frames_dir: str | Path) -> list[Path]:
    """The saved frames in order."""
    return sorted(Path(frames_dir).glob("frame_*.npz"))


def _frame_time(path: Path) -> float:
    with np.load(path) as z:
        return float(z["t_s"])


class FrameWriter:
    """Saves GIF frames' data into ``run_dir/gif_frames`` (see the module docstring).

    ``resume_at_s`` None: a fresh run, any earlier frames are removed. Otherwise frames later than
    it are removed (they are made again) and numbering goes on after the last kept one.
    """

    def __init__(self, run_dir: str | Path, *, fps: int, width_px: int, every_s: float,
                 resume_at_s: float | None = None):
        self.dir = Path(run_dir) / FRAMES_DIR
        if resume_at_s is None:
            shutil.rmtree(self.dir, ignore_errors=True)
        self.dir.mkdir(parents=True, exist_ok=True)
        for tmp in self.dir.glob(".*"):             # temporaries of a write cut short by a kill
            tmp.unlink()
        kept = []
        tol = 1e-9 * max(1.0, abs(resume_at_s or 0.0))
        for p in frame_paths(self.dir):
            if resume_at_s is not None and _frame_time(p) <= resume_at_s + tol:
                kept.append(p)
            else:
                p.unlink()
        self.n_frames = len(kept)
        self._next = int(kept[-1].stem.split("_")[1]) + 1 if kept else 0
        self._static = (self.dir / STATIC).is_file()
        atomic_write_json(self.dir / META, dict(fps=int(fps), width_px=int(width_px),
                                                every_s=float(every_s)))
        self.write_s = 0.0          # wall time add() held the run
        self.write_cpu_s = 0.0      # its CPU time (this thread)

    def add(self, t_s: float, positions, radii, colour, colour_label: str, bucket_world_m,
            teeth_world_m, rope_lines, cutting_force_N: float, rope_slack=None, phase: str = "",
            pitch_rad: float = float("nan")) -> Path:
        """Save one frame: positions (N, 2) m, radii (N,) m (saved with the first frame only),
        colour (N,) in the unit of ``colour_label``, world-frame bucket and teeth polygons (m),
        rope lines as (p0, p1) world points (m), the teeth force magnitude (N)."""
        t0, c0 = time.perf_counter(), time.thread_time()
        if not self._static:
            atomic_savez(self.dir / STATIC, radius_m=np.asarray(radii, dtype=np.float32))
            self._static = True
        path = self.dir / f"frame_{self._next:06d}.npz"
        ropes = np.array([[np.asarray(p0, float), np.asarray(p1, float)] for p0, p1 in rope_lines],
                         dtype=float).reshape(-1, 2, 2)
        atomic_savez(path, t_s=np.float64(t_s), x_m=np.asarray(positions, dtype=np.float32),
                     colour=np.asarray(colour, dtype=np.float32), colour_label=np.array(str(colour_label)),
                     bucket_world_m=np.asarray(bucket_world_m, float).reshape(-1, 2),
                     teeth_world_m=np.asarray(teeth_world_m, float).reshape(-1, 2),
                     ropes_world_m=ropes, cutting_force_N=np.float64(cutting_force_N),
                     rope_slack=np.zeros(len(ropes), bool) if rope_slack is None else np.asarray(rope_slack, bool),
                     phase=np.array(str(phase)), pitch_rad=np.float64(pitch_rad))
        self._next += 1
        self.n_frames += 1
        self.write_s += time.perf_counter() - t0
        self.write_cpu_s += time.thread_time() - c0
        return path


def load_frame(path: str | Path) -> dict:
    """One saved frame as a dict of arrays (``t_s``, ``cutting_force_N`` as floats)."""
    with np.load(path) as z:
        d = {k: z[k] for k in z.files}
    d["t_s"], d["cutting_force_N"] = float(d["t_s"]), float(d["cutting_force_N"])
    d["colour_label"] = str(d["colour_label"])
    d["phase"] = str(d["phase"]) if "phase" in d else ""
    d["pitch_rad"] = float(d["pitch_rad"]) if "pitch_rad" in d else float("nan")
    if "rope_slack" not in d:
        d["rope_slack"] = np.zeros(len(d["ropes_world_m"]), bool)
    return d


# ================================================================ rendering (after the run)
def palette(cmap_name: str = "viridis") -> np.ndarray:
    """(256, 3) uint8: the reserved colours, N_LEVELS colormap levels, then their rims."""
    from matplotlib import colormaps

    levels = colormaps[cmap_name](np.linspace(0.0, 1.0, N_LEVELS))[:, :3] * 255.0
    pal = np.vstack([np.array(_RESERVED_RGB, float), np.round(levels), np.round(levels * RIM_SHADE)])
    return pal.astype(np.uint8)


def colour_index(values, lo: float, hi: float) -> np.ndarray:
    """Palette index of each value's level in [lo, hi] (clipped); NaN -> IDX_NAN."""
    with np.errstate(invalid="ignore"):
        level = np.rint((np.asarray(values, float) - lo) / (hi - lo) * (N_LEVELS - 1))
    idx = np.full(level.shape, IDX_NAN, dtype=np.uint8)
    ok = np.isfinite(level)
    idx[ok] = N_RESERVED + np.clip(level[ok], 0, N_LEVELS - 1).astype(np.uint8)
    return idx


@dataclass(frozen=True)
class Layout:
    """Pixel geometry: header band on top, plot area below it, colour-bar panel on the right.
    World (x, y) -> pixel (col, row): ``col = (x - x_min) s``, ``row = HEADER_PX + (y_max - y) s``."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float
    width_px: int

    @property
    def panel_px(self) -> int:
        return PANEL_PX if self.width_px >= PANEL_MIN_WIDTH_PX else 0

    @property
    def plot_w(self) -> int:
        return self.width_px - self.panel_px

    @property
    def scale_px_per_m(self) -> float:
        return self.plot_w / (self.x_max_m - self.x_min_m)

    @property
    def plot_h(self) -> int:
        return max(48, int(math.ceil((self.y_max_m - self.y_min_m) * self.scale_px_per_m)))

    @property
    def height_px(self) -> int:
        return HEADER_PX + self.plot_h

    def to_px(self, pts) -> np.ndarray:
        """World points (K, 2), m -> pixel coordinates (col, row) in the whole frame."""
        p = np.asarray(pts, dtype=float).reshape(-1, 2)
        s = self.scale_px_per_m
        return np.column_stack([(p[:, 0] - self.x_min_m) * s, HEADER_PX + (self.y_max_m - p[:, 1]) * s])

    @staticmethod
    def around(frame: dict, radii, width_px: int, buckets=None) -> "Layout":
        """Around ``frame``'s discs and bucket and every bucket outline in ``buckets`` (world, m)."""
        pos = np.asarray(frame["x_m"], float)
        ok = np.all(np.isfinite(pos), axis=1)
        r = float(np.max(radii[ok])) if ok.any() else 0.0
        bucket = frame["bucket_world_m"][np.all(np.isfinite(frame["bucket_world_m"]), axis=1)]
        more = [b[np.all(np.isfinite(b), axis=1)] for b in (buckets or [])]
        pts = np.vstack([pos[ok] + r, pos[ok] - r, bucket, *more])
        if not len(pts):
            raise ValueError("gif: the first frame has no finite disc or bucket point to frame")
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.04 * float(max(np.max(hi - lo), 1e-3))
        head = float(np.ptp(bucket[:, 1])) if len(bucket) else 0.0   # room to lift the load
        return Layout(lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad + head, int(width_px))


class _ColourScale:
    """0 (or the 1st percentile if negative) to the running max of each frame's 99th percentile."""

    def __init__(self):
        self.lo, self.hi = None, None

    def update(self, val) -> tuple[float, float]:
        fin = val[np.isfinite(val)]
        if len(fin):
            lo = 0.0 if fin.min() >= 0.0 else float(np.percentile(fin, 1.0))
            hi = float(np.percentile(fin, 99.0))
            self.lo = lo if self.lo is None else min(self.lo, lo)
            self.hi = hi if self.hi is None else max(self.hi, hi)
        if self.lo is None:
            return 0.0, 1.0
        if not self.hi > self.lo:
            self.hi = self.lo + max(abs(self.lo), 1.0) * 1e-6
        return self.lo, self.hi


def _format_force(f_N: float) -> str:
    if not math.isfinite(f_N):
        return "n/a"
    for scale, unit, fmt in ((1e6, "MN", ".2f"), (1e3, "kN", ".1f")):
        if abs(f_N) >= scale:
            return f"{f_N / scale:{fmt}} {unit}"
    return f"{f_N:.0f} N"


def _fonts():
    from PIL import ImageFont

    return ImageFont.load_default(size=13), ImageFont.load_default(size=11)


def draw_frame(frame: dict, radii, lay: Layout, lo: float, hi: float, fonts=None):
    """One frame as a palette image ("P" mode, indices into ``palette()``, palette not yet set)."""
    from PIL import Image, ImageDraw

    font, small = fonts or _fonts()
    im = Image.new("P", (lay.width_px, lay.height_px), IDX_BACKGROUND)
    d = ImageDraw.Draw(im)
    d.fontmode = "1"                  # no anti-aliasing: every pixel stays a palette index
    px = lay.to_px(frame["x_m"])
    r_px = np.asarray(radii, float) * lay.scale_px_per_m
    idx = colour_index(frame["colour"], lo, hi)
    rim = np.where((idx >= N_RESERVED) & (r_px >= RIM_MIN_RADIUS_PX), idx + N_LEVELS, idx)
    ok = np.all(np.isfinite(px), axis=1) & np.isfinite(r_px)
    ok &= (px[:, 0] + r_px >= 0) & (px[:, 0] - r_px <= lay.plot_w) & (px[:, 1] + r_px >= HEADER_PX)
    # Pillow's ellipse fills the pixels whose centres lie inside the box; half a pixel at least,
    # so a disc smaller than a pixel still shows as one
    r_draw = np.maximum(r_px, 0.5)
    boxes = np.column_stack([px[:, 0] - r_draw, px[:, 1] - r_draw, px[:, 0] + r_draw, px[:, 1] + r_draw])
    rimmed = ok & (rim != idx)
    for box, fill in zip(boxes[ok & ~rimmed].tolist(), idx[ok & ~rimmed].tolist()):
        d.ellipse(box, fill=fill)
    for box, fill, edge in zip(boxes[rimmed].tolist(), idx[rimmed].tolist(), rim[rimmed].tolist()):
        d.ellipse(box, fill=fill, outline=edge)
    for (p0, p1), slack in zip(frame["ropes_world_m"], frame["rope_slack"]):
        if np.all(np.isfinite(p0)) and np.all(np.isfinite(p1)):
            q = lay.to_px(np.array([p0, p1]))
            if not slack:
                d.line([tuple(q[0]), tuple(q[1])], fill=IDX_ROPE, width=2)
                continue
            # a slack span: grey dashes of 6 px every 10 px
            n = max(int(np.hypot(*(q[1] - q[0])) // 10), 1)
            for k in range(n):
                a, b = q[0] + (q[1] - q[0]) * (k / n), q[0] + (q[1] - q[0]) * ((k + 0.6) / n)
                d.line([tuple(a), tuple(b)], fill=IDX_NAN, width=2)
    bucket = frame["bucket_world_m"][np.all(np.isfinite(frame["bucket_world_m"]), axis=1)]
    if len(bucket) >= 2:
        q = [tuple(p) for p in lay.to_px(bucket)]
        d.line(q + [q[0]], fill=IDX_BUCKET, width=2, joint="curve")
    teeth = frame["teeth_world_m"][np.all(np.isfinite(frame["teeth_world_m"]), axis=1)]
    if len(teeth) >= 3:
        d.polygon([tuple(p) for p in lay.to_px(teeth)], fill=IDX_TEETH, outline=IDX_TEETH)
    # header band, frame border and the colour bar panel (drawn last: overlays stay in the plot)
    d.rectangle([0, 0, lay.width_px - 1, HEADER_PX - 1], fill=IDX_HEADER)
    if lay.panel_px:
        d.rectangle([lay.plot_w, HEADER_PX, lay.width_px - 1, lay.height_px - 1], fill=IDX_HEADER)
    d.rectangle([0, HEADER_PX, lay.plot_w - 1, lay.height_px - 1], outline=IDX_FRAME)
    head = f"t = {frame['t_s']:7.3f} s    cutting force = {_format_force(frame['cutting_force_N'])}"
    if math.isfinite(frame.get("pitch_rad", float("nan"))):
        head += f"    pitch = {math.degrees(frame['pitch_rad']):6.1f} deg"
    if frame.get("phase"):
        head += f"    {frame['phase']}"
    d.text((6, 4), head, fill=IDX_TEXT, font=font)
    if lay.panel_px:
        x0, x1 = lay.plot_w + 10, lay.plot_w + 24
        y0, y1 = HEADER_PX + 20, lay.height_px - 18
        for row in range(y0, y1):     # levels from hi (top) to lo (bottom)
            lev = round((y1 - 1 - row) / max(y1 - 1 - y0, 1) * (N_LEVELS - 1))
            d.line([(x0, row), (x1 - 1, row)], fill=N_RESERVED + lev)
        d.rectangle([x0 - 1, y0 - 1, x1, y1], outline=IDX_FRAME)
        for y, v in ((y0 - 6, hi), ((y0 + y1) // 2 - 6, 0.5 * (lo + hi)), (y1 - 8, lo)):
            d.text((x1 + 3, y), f"{v:.3g}", fill=IDX_TEXT, font=small)
        for k, line in enumerate(textwrap.wrap(frame["colour_label"], 13)[:2]):
            d.text((lay.plot_w + 4, 3 + 12 * k), line, fill=IDX_TEXT, font=small)
    return im


@dataclass(frozen=True)
class RenderResult:
    path: Path
    n_frames: int
    size_px: tuple[int, int]
    render_s: float           # wall time drawing the frames
    render_cpu_s: float       # CPU time of the same (this thread)
    encode_s: float           # wall time encoding and writing the GIF


def render_gif(run_dir: str | Path, *, fps: int | None = None, width_px: int | None = None,
               out: str | Path | None = None, cmap: str = "viridis") -> RenderResult:
    """Draw ``run_dir/gif_frames`` into a GIF (default ``run_dir/cutting.gif``), atomically.

    ``fps`` and ``width_px`` default to the run's (``gif_frames/meta.json``). Raises
    FileNotFoundError naming the folder when it holds no frame."""
    frames_dir = Path(run_dir) / FRAMES_DIR
    paths = frame_paths(frames_dir)
    if not paths or not (frames_dir / STATIC).is_file():
        raise FileNotFoundError(f"{frames_dir}: no saved GIF frames (was the run made with --gif?)")
    meta = json.loads((frames_dir / META).read_text())
    fps = int(meta["fps"] if fps is None else fps)
    width_px = int(meta["width_px"] if width_px is None else width_px)
    if not 1 <= fps <= 100:
        raise ValueError(f"fps: must be in [1, 100], got {fps}")
    if not 64 <= width_px <= 4096:
        raise ValueError(f"width_px: must be in [64, 4096], got {width_px}")
    with np.load(frames_dir / STATIC) as z:
        radii = z["radius_m"].astype(float)
    t0, c0 = time.perf_counter(), time.thread_time()
    fonts, scale, lay, images = _fonts(), _ColourScale(), None, []
    buckets = []
    for p in paths:                  # every frame's bucket, so that a hoisted bucket stays in view
        with np.load(p) as z:
            buckets.append(np.asarray(z["bucket_world_m"], float).reshape(-1, 2))
    pal = palette(cmap).reshape(-1).tolist()
    for p in paths:
        fr = load_frame(p)
        if len(fr["x_m"]) != len(radii):
            raise ValueError(f"{p}: {len(fr['x_m'])} discs, but {frames_dir / STATIC} has {len(radii)}")
        lay = lay or Layout.around(fr, radii, width_px, buckets)
        lo, hi = scale.update(fr["colour"].astype(float))
        im = draw_frame(fr, radii, lay, lo, hi, fonts)
        im.putpalette(pal)
        images.append(im)
    render_s, render_cpu_s = time.perf_counter() - t0, time.thread_time() - c0
    t1 = time.perf_counter()
    path = Path(out) if out is not None else Path(run_dir) / GIF_NAME
    with atomic_file(path, "wb") as f:
        images[0].save(f, format="GIF", save_all=True, append_images=images[1:],
                       duration=int(round(1000.0 / fps)), loop=0, optimize=False, disposal=1)
    return RenderResult(path, len(images), (lay.width_px, lay.height_px), render_s, render_cpu_s,
                        time.perf_counter() - t1)


def main(argv: list[str] | None = None) -> int:
    """``python -m coupling.gif RUN_DIR [--fps N] [--width-px N] [--out PATH]``; exit 2 when the
    folder holds no frames or an option is out of range."""
    import argparse

    p = argparse.ArgumentParser(prog="python -m coupling.gif",
                                description="Render cutting.gif from a run's saved frames (gif_frames/).")
    p.add_argument("run_dir", type=Path)
    p.add_argument("--fps", type=int, default=None, help="playback frames per second (default: the run's)")
    p.add_argument("--width-px", type=int, default=None, help="frame width, px (default: the run's)")
    p.add_argument("--out", type=Path, default=None, help="GIF path (default RUN_DIR/cutting.gif)")
    a = p.parse_args(argv)
    try:
        r = render_gif(a.run_dir, fps=a.fps, width_px=a.width_px, out=a.out)
    except (FileNotFoundError, ValueError) as exc:
        print(f"coupling.gif: {exc}")
        return 2
    print(f"{r.path}: {r.n_frames} frames, {r.size_px[0]} x {r.size_px[1]} px, "
          f"{1e3 * r.render_s / r.n_frames:.1f} ms/frame to draw, {r.encode_s:.2f} s to encode")
    return 0

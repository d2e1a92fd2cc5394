"""The GIF from saved frames (coupling.io.gif): frames saved in the run folder, dropped after the
checkpoint time on resume, and redrawn by ``python -m coupling.gif`` with every disc where its
saved position says."""
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageSequence

from coupling.io import gif as G

REPO = Path(__file__).resolve().parents[1]
RADIUS_M = 0.25
V_HIGH = 2.0


def scene(k: int):
    """Frame k: 12 discs on a row that moves 0.5 m right per frame, every third one of colour 0
    (the low end of the scale), the others V_HIGH (its top); a bucket and its teeth to the right."""
    x = np.column_stack([1.0 + 1.0 * np.arange(12) + 0.5 * k, np.full(12, 1.0)])
    colour = np.where(np.arange(12) % 3 == 0, 0.0, V_HIGH)
    bucket = np.array([[16.0, 0.5], [19.0, 0.5], [19.0, 3.0], [16.0, 3.0]])
    teeth = np.array([[16.0, 0.5], [15.4, 0.3], [16.0, 1.0]])
    ropes = [((30.0, 20.0), (17.5, 3.0)), ((-40.0, 0.5), (16.0, 1.5))]   # from far off the view
    return x, colour, bucket, teeth, ropes


def save_run(run_dir, n=4, **kw):
    fw = G.FrameWriter(run_dir, fps=kw.get("fps", 10), width_px=kw.get("width_px", 400), every_s=0.1,
                       resume_at_s=kw.get("resume_at_s"))
    for k in range(kw.get("start", 0), n):
        x, colour, bucket, teeth, ropes = scene(k)
        fw.add(0.1 * k, x, np.full(12, RADIUS_M), colour, "speed (m/s)", bucket, teeth, ropes, 1500.0 * k)
    return fw


def test_frames_are_saved_with_their_data_and_resume_drops_the_later_ones(tmp_path):
    run = tmp_path / "run"
    fw = save_run(run, n=5)
    paths = G.frame_paths(run / G.FRAMES_DIR)
    assert [p.name for p in paths] == [f"frame_{k:06d}.npz" for k in range(5)] and fw.n_frames == 5
    f3 = G.load_frame(paths[3])
    x, colour, bucket, teeth, ropes = scene(3)
    assert f3["t_s"] == pytest.approx(0.3) and f3["cutting_force_N"] == 4500.0
    np.testing.assert_array_equal(f3["x_m"], x.astype(np.float32))
    np.testing.assert_array_equal(f3["colour"], colour)
    np.testing.assert_array_equal(f3["bucket_world_m"], bucket)
    np.testing.assert_array_equal(f3["ropes_world_m"], np.array(ropes, float))
    assert f3["colour_label"] == "speed (m/s)"
    # a resume at t = 0.2 s keeps frames 0-2 and goes on numbering after them
    fw = save_run(run, n=4, start=3, resume_at_s=0.2)
    assert fw.n_frames == 4
    assert [G.load_frame(p)["t_s"] for p in G.frame_paths(run / G.FRAMES_DIR)] == pytest.approx([0, .1, .2, .3])
    # a fresh run starts from no frame at all
    assert G.FrameWriter(run, fps=10, width_px=400, every_s=0.1).n_frames == 0
    assert G.frame_paths(run / G.FRAMES_DIR) == []


def test_redraw_from_the_command_line_puts_every_disc_where_its_frame_says(tmp_path):
    run = tmp_path / "run"
    save_run(run, n=4)
    out = tmp_path / "redrawn.gif"
    res = subprocess.run([sys.executable, "-m", "coupling.gif", str(run), "--fps", "5", "--width-px", "480",
                          "--out", str(out)], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    first = G.load_frame(G.frame_paths(run / G.FRAMES_DIR)[0])
    lay = G.Layout.around(first, np.full(12, RADIUS_M), 480)
    assert lay.scale_px_per_m * RADIUS_M > 4              # discs big enough to probe their centre
    pal = G.palette()
    low, high = pal[G.N_RESERVED], pal[G.N_RESERVED + G.N_LEVELS - 1]
    white = pal[0]
    with Image.open(out) as gif:
        assert gif.n_frames == 4 and gif.size == (480, lay.height_px)
        assert gif.info["duration"] == 200                  # 5 fps
        for k, im in enumerate(ImageSequence.Iterator(gif)):
            rgb = np.asarray(im.convert("RGB"))
            x, colour, *_ = scene(k)
            for (c, r), v in zip(np.rint(lay.to_px(x)).astype(int), colour):
                want = low if v == 0.0 else high
                assert rgb[r, c].tolist() == want.tolist(), (k, c, r)
            # half-way between two neighbours (1 m apart, radius 0.25 m): background
            gap = np.rint(lay.to_px(x[:-1] + [0.5, 0.0])).astype(int)
            assert all(rgb[r, c].tolist() == white.tolist() for c, r in gap)
            # and where the row was one frame earlier but is no longer, background too
            if k:
                c, r = np.rint(lay.to_px(scene(k - 1)[0][:1])).astype(int)[0]
                assert rgb[r, c].tolist() == white.tolist()
    # the default target is the run's cutting.gif, at the run's own fps and width
    assert G.main([str(run)]) == 0
    with Image.open(run / G.GIF_NAME) as gif:
        assert gif.size[0] == 400 and gif.info["duration"] == 100 and gif.n_frames == 4


def test_render_refuses_a_run_without_frames(tmp_path, capsys):
    assert G.main([str(tmp_path)]) == 2
    assert "gif_frames" in capsys.readouterr().out
    save_run(tmp_path, n=1)
    assert G.main([str(tmp_path), "--width-px", "10"]) == 2
    assert not (tmp_path / G.GIF_NAME).exists()


def test_saving_a_frame_is_cheap_against_drawing_it(tmp_path):
    """16k discs (the bench's count): the loop pays for writing the arrays, the drawing comes
    later. Counters, not wall time: the saved file is the raw float32 arrays, nothing drawn."""
    n = 16384
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 30, (n, 2))
    fw = G.FrameWriter(tmp_path, fps=12, width_px=640, every_s=0.05)
    path = fw.add(0.0, x, np.full(n, 0.03), rng.uniform(0, 1, n), "speed (m/s)",
                  np.zeros((4, 2)) + [20, 5], np.zeros((3, 2)) + [20, 5], [], 0.0)
    # 2 float32 per disc position and 1 per colour, plus the zip headers: no image in the frame
    assert 12 * n <= path.stat().st_size < 12 * n + 4096
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o666 & ~_umask()


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m

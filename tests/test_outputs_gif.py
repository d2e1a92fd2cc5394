"""GIF recorder: frame throttling, exact disc colours, overlays and clipping (coupling.animation)."""
import numpy as np
import pytest
from matplotlib import colormaps
from PIL import Image

from coupling.animation import (
    HEADER_PX,
    N_LEVELS,
    PANEL_PX,
    GifRecorder,
    Viewport,
    clip_segment,
)

VP = Viewport(0.0, 10.0, 0.0, 5.0)
WIDTH = 400 + PANEL_PX  # plot area 400 px wide: 40 px per metre


def pixel_of(x, y, vp=VP, plot_w=400):
    """World point -> (row, col) in the frame: col = (x - x_min) s, row = header + (y_max - y) s."""
    s = plot_w / (vp.x_max_m - vp.x_min_m)
    return int(round(HEADER_PX + (vp.y_max_m - y) * s)), int(round((x - vp.x_min_m) * s))


def read_frames(path):
    im = Image.open(path)
    frames = []
    for k in range(im.n_frames):
        im.seek(k)
        frames.append(np.array(im.convert("RGB")))
    return frames


def level_tolerance(cmap, v):
    """Largest channel change of the colormap within half a palette level of v (0..255 units)."""
    h = 0.5 / (N_LEVELS - 1)
    c = np.array([cmap(np.clip(u, 0, 1))[:3] for u in (v - h, v, v + h)]) * 255.0
    return np.abs(c - c[1]).max() + 1.0


def two_disc_frame(rec, t, values=(0.2, 0.8), cutting=1.0e5):
    pos = np.array([[2.0, 2.0], [7.0, 3.0]])
    rad = np.array([0.5, 0.4])
    bucket = np.array([[4.0, 1.0], [6.0, 1.0], [6.0, 2.5], [4.0, 2.5]])
    teeth = np.array([[6.0, 1.0], [6.6, 0.9], [6.0, 1.3]])
    ropes = [((5.0, 2.5), (50.0, 80.0)), ((6.0, 1.5), (-40.0, 1.5))]
    return rec.add_frame(t, pos, rad, np.array(values), "speed_m_s", bucket, teeth, ropes, cutting)


def test_frame_count_follows_every_s(tmp_path):
    path = tmp_path / "cutting.gif"
    rec = GifRecorder(path, fps=10, every_s=0.1, width_px=WIDTH, viewport=VP, colour_range=(0, 1))
    kept = [two_disc_frame(rec, t) for t in np.arange(20) * 0.05]  # t = 0 .. 0.95 s
    assert rec.close() == path
    # frames at 0.0, 0.1, ..., 0.9 s: every second call
    assert kept == [True, False] * 10
    assert Image.open(path).n_frames == 10
    assert rec.n_frames == 10
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind


def test_disc_pixels_get_their_colour(tmp_path):
    path = tmp_path / "c.gif"
    rec = GifRecorder(path, every_s=0.0, width_px=WIDTH, viewport=VP, colour_range=(0.0, 1.0))
    two_disc_frame(rec, 0.0, values=(0.2, 0.8))
    rec.close()
    (rgb,) = read_frames(path)
    assert rgb.shape == (HEADER_PX + 200, WIDTH, 3)  # 5 m tall at 40 px/m
    cmap = colormaps["viridis"]
    for (x, y), v in (((2.0, 2.0), 0.2), ((7.0, 3.0), 0.8)):
        want = np.array(cmap(v)[:3]) * 255.0
        tol = level_tolerance(cmap, v)
        for dx, dy in ((0.0, 0.0), (0.25, 0.0), (0.0, -0.25)):  # centre and inside the rim
            r, c = pixel_of(x + dx, y + dy)
            assert np.abs(rgb[r, c].astype(float) - want).max() <= tol, (x, y, dx, dy, rgb[r, c], want)
    # beyond the radius (0.5 m = 20 px) the background shows, and the two discs differ in colour
    r, c = pixel_of(2.0, 2.0 + 0.6)
    assert tuple(rgb[r, c]) == (255, 255, 255)
    assert np.abs(rgb[pixel_of(2, 2)].astype(int) - rgb[pixel_of(7, 3)].astype(int)).max() > 50


def test_overlays_drawn_and_ropes_clipped(tmp_path):
    path = tmp_path / "c.gif"
    rec = GifRecorder(path, every_s=0.0, width_px=WIDTH, viewport=VP, colour_range=(0.0, 1.0))
    two_disc_frame(rec, 0.0)
    rec.close()
    (rgb,) = read_frames(path)
    # horizontal drag rope at y = 1.5 from x = 6 toward x = -40: visible across the left of the view
    r, c = pixel_of(1.0, 1.5)
    assert tuple(rgb[r, c]) == (150, 90, 30)
    # teeth filled in their colour
    r, c = pixel_of(6.15, 1.05)
    assert tuple(rgb[r, c]) == (220, 20, 60)
    # bucket outline: the left side x = 4 at mid-height
    r, c = pixel_of(4.0, 1.75)
    assert tuple(rgb[r, c]) == (30, 30, 30)
    # nothing drawn in the plot area away from every object
    r, c = pixel_of(9.0, 0.5)
    assert tuple(rgb[r, c]) == (255, 255, 255)
    # the text line is drawn (black pixels) and not anti-aliased into stray palette colours
    band = {tuple(p) for p in rgb[2 : HEADER_PX - 2, : WIDTH - PANEL_PX].reshape(-1, 3)}
    assert band == {(236, 236, 236), (0, 0, 0)}


def test_threaded_and_inline_rendering_agree(tmp_path):
    rng = np.random.default_rng(3)
    pos = rng.uniform([0, 0], [10, 3], size=(2000, 2))
    rad = rng.uniform(0.03, 0.12, size=2000)
    bucket = np.array([[4.0, 2.0], [6.0, 2.0], [6.0, 4.0]])
    outs = []
    for threaded in (False, True):
        p = tmp_path / f"{threaded}.gif"
        rec = GifRecorder(p, every_s=0.05, width_px=WIDTH, threaded=threaded)
        for k in range(6):
            vals = np.linalg.norm(pos - 5.0, axis=1) * k  # changing colour scale (running max)
            rec.add_frame(0.05 * k, pos + 0.01 * k, rad, vals, "speed_m_s", bucket, None, [], 10.0 * k)
        rec.close()
        outs.append(read_frames(p))
    assert len(outs[0]) == len(outs[1]) == 6
    for a, b in zip(*outs):
        np.testing.assert_array_equal(a, b)


def test_default_viewport_frames_the_bed(tmp_path):
    pos = np.array([[1.0, 0.5], [9.0, 0.5]])
    rad = np.array([0.5, 0.5])
    rec = GifRecorder(tmp_path / "v.gif", every_s=0.0, width_px=WIDTH, threaded=False, colour_range=(0, 1))
    rec.add_frame(0.0, pos, rad, np.array([0.0, 1.0]), "v", np.array([[4.0, 1.0], [5.0, 1.0], [5.0, 2.0]]))
    vp = rec._layout.vp
    assert vp.x_min_m < 0.5 and vp.x_max_m > 9.5  # both discs in view, whole
    assert vp.y_min_m < 0.0 and vp.y_max_m >= 2.0 + 1.0  # bucket top plus one bucket height
    rec.close()


def test_clip_segment_against_the_viewport():
    vp = Viewport(0.0, 4.0, 0.0, 2.0)
    # from inside to far up-right: ends on the top edge y = 2 along the line y = 1 + x / 2
    q0, q1 = clip_segment((0.0, 1.0), (40.0, 21.0), vp)
    assert q0 == pytest.approx((0.0, 1.0))
    assert q1 == pytest.approx((2.0, 2.0))
    # crossing the whole view horizontally: both ends cut at x = 0 and x = 4
    q0, q1 = clip_segment((-10.0, 0.5), (10.0, 0.5), vp)
    assert q0 == pytest.approx((0.0, 0.5)) and q1 == pytest.approx((4.0, 0.5))
    assert clip_segment((5.0, 0.0), (9.0, 3.0), vp) is None  # fully to the right
    assert clip_segment((-1.0, 3.0), (5.0, 3.0), vp) is None  # parallel, above


@pytest.mark.parametrize(
    "kwargs, key",
    [({"width_px": 10}, "width_px"), ({"fps": 0}, "fps"), ({"every_s": -1.0}, "every_s"),
     ({"colour_range": (1.0, 1.0)}, "colour_range"), ({"viewport": (0, 0, 0, 1)}, "viewport")],
)
def test_bad_options_name_the_parameter(tmp_path, kwargs, key):
    with pytest.raises(ValueError, match=key):
        GifRecorder(tmp_path / "x.gif", **kwargs)


def test_mismatched_arrays_are_rejected(tmp_path):
    rec = GifRecorder(tmp_path / "x.gif", threaded=False)
    with pytest.raises(ValueError, match="colour_values"):
        rec.add_frame(0.0, np.zeros((3, 2)), np.ones(3), np.ones(2), "v", np.zeros((3, 2)))
    assert rec.close() is None  # no frame: no file
    assert not (tmp_path / "x.gif").exists()


@pytest.mark.parametrize("threaded, spool", [(False, False), (True, False), (True, True)])
def test_too_many_frames_keeps_every_other_one_in_order(tmp_path, threaded, spool):
    path = tmp_path / "d.gif"
    rec = GifRecorder(path, every_s=0.1, width_px=WIDTH, viewport=VP, colour_range=(0, 1),
                      max_frames=8, threaded=threaded, spool_dir=tmp_path / "sp" if spool else None)
    with pytest.warns(RuntimeWarning, match="max_frames"):
        for k in range(20):  # t = 0 .. 1.9 s; the disc sits at x = 1 + 4 t so a frame shows its time
            t = 0.1 * k
            rec.add_frame(t, np.array([[1.0 + 4.0 * t, 2.5]]), np.array([0.1]), np.array([1.0]), "v",
                          np.zeros((0, 2)))
    rec.close()
    frames = read_frames(path)
    # 8 frames at 0.1 s -> 4 at 0.2 s, filled to 8 -> 4 at 0.4 s, then t = 1.6 s: 5 frames
    assert len(frames) == rec.n_frames == 5
    yellow = np.array(colormaps["viridis"](1.0)[:3]) * 255.0
    for k, rgb in enumerate(frames):
        t = 0.4 * k
        r, c = pixel_of(1.0 + 4.0 * t, 2.5)
        assert np.abs(rgb[r, c] - yellow).max() <= level_tolerance(colormaps["viridis"], 1.0), (k, t)


def test_non_finite_inputs_do_not_break_a_frame(tmp_path):
    """A disc or polygon point gone NaN is left out of the picture; the others are drawn."""
    path = tmp_path / "n.gif"
    rec = GifRecorder(path, every_s=0.0, width_px=WIDTH, viewport=VP, colour_range=(0, 1))
    pos = np.array([[2.0, 2.0], [np.nan, 1.0], [7.0, 3.0]])
    bucket = np.array([[4.0, 1.0], [np.nan, 1.0], [6.0, 2.5], [4.0, 2.5]])
    rec.add_frame(0.0, pos, np.full(3, 0.4), np.array([0.0, 0.5, np.nan]), "v", bucket, None,
                  [((np.nan, 0.0), (1.0, 1.0))], float("nan"))
    rec.close()
    (rgb,) = read_frames(path)
    viridis0 = np.array(colormaps["viridis"](0.0)[:3]) * 255.0
    assert np.abs(rgb[pixel_of(2.0, 2.0)] - viridis0).max() <= level_tolerance(colormaps["viridis"], 0.0)
    assert tuple(rgb[pixel_of(7.0, 3.0)]) == (160, 160, 160)  # a NaN value is drawn grey


def _moving_disc_frames(rec, times):
    for t in times:  # the disc moves and its value grows, so position and colour scale change
        rec.add_frame(t, np.array([[1.0 + 4.0 * t, 2.5], [5.0, 1.0]]), np.array([0.2, 0.3]),
                      np.array([1.0 + 3.0 * t, 0.5]), "speed (m/s)", np.array([[4.0, 3.0], [6.0, 3.0]]))


@pytest.mark.parametrize("threaded", [False, True])
def test_resumed_spool_gives_the_same_gif_as_an_uninterrupted_run(tmp_path, threaded):
    times = 0.1 * np.arange(10)
    whole = GifRecorder(tmp_path / "a.gif", every_s=0.1, width_px=WIDTH, spool_dir=tmp_path / "spool_a",
                        threaded=threaded)
    _moving_disc_frames(whole, times)
    whole.close()
    assert not (tmp_path / "spool_a").exists()  # spool (files and folder) removed once the GIF is written

    spool = tmp_path / "spool_b"
    killed = GifRecorder(tmp_path / "b.gif", every_s=0.1, width_px=WIDTH, spool_dir=spool, threaded=threaded)
    _moving_disc_frames(killed, times[:5])
    killed.flush()  # the checkpoint at 0.45 s: every frame up to it is on disk
    assert len(list(spool.glob("frame_*.z"))) == 5
    _moving_disc_frames(killed, times[5:8])  # ... then the process dies
    killed.flush()
    (spool / ".frame_0000009.z.junk").write_bytes(b"half")  # a write cut short by the kill
    del killed
    resumed = GifRecorder(tmp_path / "b.gif", every_s=0.1, width_px=WIDTH, spool_dir=spool,
                          resume_at_s=0.45, threaded=threaded)
    assert resumed.n_frames == 5 and not resumed.want_frame(0.45) and resumed.want_frame(0.5)
    _moving_disc_frames(resumed, times[5:])
    resumed.close()
    a, b = read_frames(tmp_path / "a.gif"), read_frames(tmp_path / "b.gif")
    assert len(a) == len(b) == 10
    for fa, fb in zip(a, b):
        np.testing.assert_array_equal(fa, fb)


def test_fresh_run_clears_an_old_spool_and_width_must_match(tmp_path):
    spool = tmp_path / "spool"
    old = GifRecorder(tmp_path / "x.gif", every_s=0.1, width_px=WIDTH, spool_dir=spool, threaded=False)
    _moving_disc_frames(old, [0.0, 0.1, 0.2])
    with pytest.raises(ValueError, match="width_px"):
        GifRecorder(tmp_path / "x.gif", width_px=WIDTH + 10, spool_dir=spool, resume_at_s=0.1)
    fresh = GifRecorder(tmp_path / "x.gif", every_s=0.1, width_px=WIDTH, spool_dir=spool, threaded=False)
    assert fresh.n_frames == 0 and not list(spool.glob("frame_*"))
    _moving_disc_frames(fresh, [0.0])
    fresh.close()
    assert Image.open(tmp_path / "x.gif").n_frames == 1

"""coupling.io.files: atomic writers leave the old file or the new one, never a part; every file
and folder gets the mode the umask gives an ordinary one; the one CSV reader."""
import json
import os
import stat

import numpy as np
import pytest

from coupling.io import files as F


def mode(p):
    return stat.S_IMODE(os.stat(p).st_mode)


@pytest.fixture(params=[0o022, 0o027, 0o002])
def umask(request):
    old = os.umask(request.param)
    yield request.param
    os.umask(old)


class Boom(Exception):
    pass


def _writers(tmp_path):
    """(name, write-to-path callable) for every writer."""
    def savefig(p):
        from matplotlib.figure import Figure

        fig = Figure(figsize=(1, 1))
        fig.add_subplot().plot([0, 1])
        F.atomic_savefig(fig, p)

    return [("text", lambda p: F.atomic_write_text(p, "a,b\n1,2\n")),
            ("bytes", lambda p: F.atomic_write_bytes(p, b"\x00\x01")),
            ("json", lambda p: F.atomic_write_json(p, {"x": np.float64(1.5), "a": np.arange(3)})),
            ("npz", lambda p: F.atomic_savez(p, x=np.arange(4.0))),
            ("csv", lambda p: F.atomic_write_csv(p, ["a", "b"], [{"a": 1, "b": None}])),
            ("png", savefig)]


def test_every_writer_gives_the_umask_mode_and_creates_parents(tmp_path, umask):
    for name, write in _writers(tmp_path):
        p = tmp_path / "new" / "deeper" / f"out.{name if name != 'bytes' else 'bin'}"
        write(p)
        assert p.is_file() and mode(p) == 0o666 & ~umask, (name, oct(mode(p)))
        assert mode(p.parent) == 0o777 & ~umask and mode(p.parent.parent) == 0o777 & ~umask
    assert sorted(q.name for q in (tmp_path / "new" / "deeper").iterdir()) == sorted(
        f"out.{n if n != 'bytes' else 'bin'}" for n, _ in _writers(tmp_path))   # no temporaries
    d = F.make_temp_dir(tmp_path / "cache", ".key-")
    assert d.name.startswith(f".key-{os.getpid()}-") and mode(d) == 0o777 & ~umask
    assert mode(tmp_path / "cache") == 0o777 & ~umask


def test_json_npz_csv_round_trip(tmp_path):
    F.atomic_write_json(tmp_path / "s.json", {"x": np.float32(0.5), "v": np.array([1, 2])})
    assert json.loads((tmp_path / "s.json").read_text()) == {"x": 0.5, "v": [1, 2]}
    with pytest.raises(ValueError):
        F.atomic_write_json(tmp_path / "nan.json", {"x": float("nan")}, allow_nan=False)
    assert not (tmp_path / "nan.json").exists()
    F.atomic_savez(tmp_path / "a.data", x=np.arange(3.0))        # exactly that name, no ".npz" added
    with np.load(tmp_path / "a.data") as z:
        np.testing.assert_array_equal(z["x"], [0.0, 1.0, 2.0])
    F.atomic_write_csv(tmp_path / "t.csv", ["t_s", "f_N", "status"],
                       [{"t_s": 0.0, "f_N": 1.5, "status": "ok", "extra": 9}, {"t_s": 0.1, "status": "x"}])
    assert (tmp_path / "t.csv").read_text() == "t_s,f_N,status\n0.0,1.5,ok\n0.1,,x\n"
    c = F.read_csv(tmp_path / "t.csv")
    assert set(c) == {"t_s", "f_N"}                                  # the text column is left out
    np.testing.assert_array_equal(c["t_s"], [0.0, 0.1])
    assert c["f_N"][0] == 1.5 and np.isnan(c["f_N"][1])             # a blank cell is NaN


def test_read_csv_keeps_a_numeric_column_with_a_stray_text_cell(tmp_path):
    p = tmp_path / "s.csv"
    p.write_text("r_m, F_N ,empty\n0.1,5.0,\n0.05,error,\n")
    c = F.read_csv(p)
    assert set(c) == {"r_m", "F_N", "empty"}                         # header names stripped
    assert c["F_N"][0] == 5.0 and np.isnan(c["F_N"][1]) and np.isnan(c["empty"]).all()
    (tmp_path / "e.csv").write_text("")
    with pytest.raises(ValueError, match="e.csv"):
        F.read_csv(tmp_path / "e.csv")


@pytest.mark.parametrize("how", ["text", "file", "path", "npz"])
def test_a_write_that_raises_leaves_the_old_file_and_no_temporary(tmp_path, how):
    p = tmp_path / "keep.dat"
    p.write_bytes(b"old")

    class Unserialisable:
        pass

    with pytest.raises((Boom, TypeError, AttributeError)):
        if how == "text":
            F.atomic_write_json(p, {"x": Unserialisable()})          # fails while serialising
        elif how == "file":
            with F.atomic_file(p) as f:
                f.write(b"half of the new content")
                raise Boom
        elif how == "path":
            with F.atomic_path(p) as tmp:
                tmp.write_bytes(b"partial")
                raise Boom
        else:
            F.atomic_savez(p, x=np.arange(3), y=Unserialisable())    # np.save refuses pickling
    assert p.read_bytes() == b"old"
    assert [q.name for q in tmp_path.iterdir()] == ["keep.dat"]


def test_publish_dir_replaces_or_yields_to_an_earlier_publisher(tmp_path):
    final = tmp_path / "entry"
    a = F.make_temp_dir(tmp_path, ".entry-")
    (a / "x").write_text("a")
    assert F.publish_dir(a, final) and (final / "x").read_text() == "a" and not a.exists()
    b = F.make_temp_dir(tmp_path, ".entry-")
    (b / "x").write_text("b")
    assert F.publish_dir(b, final) is False                          # someone published it first
    assert (final / "x").read_text() == "a" and not b.exists()
    c = F.make_temp_dir(tmp_path, ".entry-")
    (c / "x").write_text("c")
    assert F.publish_dir(c, final, replace=True) and (final / "x").read_text() == "c"
    assert sorted(q.name for q in tmp_path.iterdir()) == ["entry"]

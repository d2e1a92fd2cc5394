"""The quick-start script of docs/DEM.md runs and does what it says."""
import contextlib
import io
import re
from pathlib import Path


def test_quick_start_script_runs(taichi_runtime):
    text = (Path(__file__).resolve().parents[1] / "docs" / "DEM.md").read_text()
    script = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    out = io.StringIO()
    ns = {}
    with contextlib.redirect_stdout(out):
        exec(compile(script, "docs/DEM.md", "exec"), ns)
    assert 200 <= ns["sim"].n_discs <= 1000
    assert abs(-ns["walls_N"][1] - ns["weight_N"]) < 0.005 * ns["weight_N"]
    assert "walls carry" in out.getvalue()

"""The quick-start script of README.md and docs/DEM.md runs and does what it says."""
import contextlib
import io
import re
from pathlib import Path

import pytest


@pytest.mark.parametrize("doc", ["README.md", "docs/DEM.md"])
def test_quick_start_script_runs(taichi_runtime, doc):
    text = (Path(__file__).resolve().parents[1] / doc).read_text()
    script = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    assert "td.Simulation(" in script and "add_segment" in script
    out = io.StringIO()
    ns = {}
    with contextlib.redirect_stdout(out):
        exec(compile(script, doc, "exec"), ns)
    assert 200 <= ns["sim"].n_discs <= 1000
    assert abs(-ns["walls_N"][1] - ns["weight_N"]) < 0.005 * ns["weight_N"]
    assert "walls carry" in out.getvalue()

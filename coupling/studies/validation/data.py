"""Reading what other commands wrote (JSON summaries; CSVs with ``coupling.io.files.read_csv``) and running them."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]


def repo_relative(path: str | os.PathLike) -> str:
    """``path`` resolved, as shown in a case's run: relative to the repository when inside it."""
    full = Path(path).resolve()
    return str(full.relative_to(REPO) if full.is_relative_to(REPO) else full)


def read_json(path: str | os.PathLike) -> dict:
    return json.loads(Path(path).read_text())


def need(cols: dict, *names: str) -> None:
    missing = [n for n in names if n not in cols]
    if missing:
        raise KeyError(f"column(s) {missing} missing; present: {sorted(cols)[:40]}")


def run_module(module: str, args: list[str], timeout_s: float, log=print) -> None:
    """``python -m module args`` in a fresh process from the repository root; raise on failure."""
    cmd = [sys.executable, "-m", module, *map(str, args)]
    log("[validate]   $ " + " ".join(cmd))
    p = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=timeout_s)
    if p.returncode != 0:
        tail = (p.stdout[-1500:] + "\n" + p.stderr[-2500:]).strip()
        raise RuntimeError(f"`python -m {module}` exited {p.returncode}: {tail}")

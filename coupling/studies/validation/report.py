"""Validation case results, the comparison against a reference, and the Markdown report.

A case measures one number (with its unit) and compares it with a reference that has a source and a
tolerance.  References, sources and tolerances live in one YAML file
(``configs/validation/references.yaml``), keyed by case id, so that every number the report compares
against can be read, cited and audited in one place.  A case whose entry is missing there has no
source and no tolerance: its status is ``reference missing``, which counts as a failure.

Comparison kinds (``compare`` in the YAML):
  value        |measured - reference| <= abs_tol, or <= rel_tol * |reference|
  range        lo - margin <= measured <= hi + margin   (difference: distance outside [lo, hi])
  upper_bound  measured <= value                        (difference: measured - value)
  lower_bound  measured >= value                        (difference: measured - value)
  factor       value / factor <= measured <= value * factor (same sign; for order-of-magnitude checks)
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from coupling.io.files import atomic_write_text

PASS = "pass"
FAIL = "fail"
ERROR = "error"
MISSING = "reference missing"
STATUSES = (PASS, FAIL, ERROR, MISSING)
_COMPARES = ("value", "range", "upper_bound", "lower_bound", "factor")
# validation: a measurement against a reference the run did not take as an input; consistency: one that
# repeats an input, holds by construction, or is judged against a band this project chose (not validation)
KINDS = ("validation", "consistency")


@dataclass(frozen=True)
class Reference:
    """One entry of the references file: what a measurement is compared with."""

    case_id: str
    source: str
    compare: str
    unit: str = ""
    value: float | None = None          # fixed reference value (else the case computes it)
    range: tuple[float, float] | None = None
    rel_tol: float | None = None
    abs_tol: float | None = None
    margin: float = 0.0
    factor: float | None = None
    why_tolerance: str = ""
    kind: str = "validation"            # one of KINDS

    @staticmethod
    def from_dict(case_id: str, d: dict) -> "Reference":
        allowed = {"source", "compare", "unit", "value", "range", "rel_tol", "abs_tol", "margin",
                   "factor", "why_tolerance", "kind"}
        unknown = set(d) - allowed
        if unknown:
            raise ValueError(f"references.{case_id}: unknown key(s) {sorted(unknown)}; "
                             f"allowed: {sorted(allowed)}")
        if not str(d.get("source", "")).strip():
            raise ValueError(f"references.{case_id}.source is required (author/year/equation or "
                             "the paper's figure/section)")
        kind = str(d.get("kind", "validation"))
        if kind not in KINDS:
            raise ValueError(f"references.{case_id}.kind={kind!r}; allowed: {', '.join(KINDS)}")
        cmp_ = d.get("compare", "value")
        if cmp_ not in _COMPARES:
            raise ValueError(f"references.{case_id}.compare={cmp_!r}; allowed: {', '.join(_COMPARES)}")
        rng = d.get("range")
        if rng is not None:
            if len(rng) != 2 or float(rng[0]) > float(rng[1]):
                raise ValueError(f"references.{case_id}.range must be [lo, hi] with lo <= hi, got {rng}")
            rng = (float(rng[0]), float(rng[1]))
        if cmp_ == "range" and rng is None:
            raise ValueError(f"references.{case_id}: compare=range needs range: [lo, hi]")
        for k in ("rel_tol", "abs_tol", "margin"):
            if d.get(k) is not None and not float(d[k]) >= 0.0:
                raise ValueError(f"references.{case_id}.{k} must be >= 0, got {d[k]}")
        if cmp_ == "value" and d.get("rel_tol") is None and d.get("abs_tol") is None:
            raise ValueError(f"references.{case_id}: compare=value needs rel_tol or abs_tol")
        if cmp_ == "factor" and not (d.get("factor") is not None and float(d["factor"]) > 1.0):
            raise ValueError(f"references.{case_id}: compare=factor needs factor > 1")
        return Reference(case_id=case_id, source=" ".join(str(d["source"]).split()), compare=cmp_,
                         unit=str(d.get("unit", "")),
                         value=None if d.get("value") is None else float(d["value"]), range=rng,
                         rel_tol=None if d.get("rel_tol") is None else float(d["rel_tol"]),
                         abs_tol=None if d.get("abs_tol") is None else float(d["abs_tol"]),
                         margin=float(d.get("margin", 0.0) or 0.0),
                         factor=None if d.get("factor") is None else float(d["factor"]),
                         why_tolerance=" ".join(str(d.get("why_tolerance", "")).split()), kind=kind)

    def tolerance_text(self) -> str:
        if self.compare == "value":
            parts = []
            if self.rel_tol is not None:
                parts.append(f"|rel| <= {self.rel_tol:g}")
            if self.abs_tol is not None:
                parts.append(f"|abs| <= {self.abs_tol:g} {self.unit}".rstrip())
            return " or ".join(parts)
        if self.compare == "range":
            lo, hi = self.range
            m = f" (margin {self.margin:g})" if self.margin else ""
            return f"within [{lo:g}, {hi:g}] {self.unit}{m}".rstrip()
        v = "the reference" if self.value is None else f"{self.value:g} {self.unit}".rstrip()
        if self.compare == "factor":
            return f"within a factor {self.factor:g} of {v} (same sign)"
        if self.compare == "upper_bound":
            return f"<= {v}"
        return f">= {v}"


def load_references(path: str | os.PathLike) -> dict[str, Reference]:
    """Parse the references YAML ({case_id: {...}}) into frozen :class:`Reference` objects."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"references file {p} not found")
    raw = yaml.safe_load(p.read_text()) or {}
    if not isinstance(raw, dict):
        raise ValueError(f"{p}: top level must be a mapping of case id to reference")
    return {str(k): Reference.from_dict(str(k), v or {}) for k, v in raw.items()}


@dataclass
class Measured:
    """What a case function returns for one case id."""

    value: float | None
    run: dict[str, Any] = field(default_factory=dict)     # what was run: config / parameters
    reference_value: float | None = None                  # computed reference (formula), if any
    figures: list[str] = field(default_factory=list)
    note: str = ""
    table: str = ""          # a markdown table shown under the case (e.g. a ladder's rows with intervals)


@dataclass
class CaseResult:
    id: str
    title: str
    family: str
    status: str
    run: dict[str, Any] = field(default_factory=dict)
    measured: float | None = None
    unit: str = ""
    reference: str = ""               # reference value as text (number or range)
    reference_value: float | None = None
    source: str = ""
    abs_diff: float | None = None
    rel_diff: float | None = None
    tolerance: str = ""
    why_tolerance: str = ""
    figures: list[str] = field(default_factory=list)
    note: str = ""
    message: str = ""
    elapsed_s: float = 0.0
    table: str = ""
    kind: str = "validation"          # the reference's kind (KINDS)

    @property
    def failed(self) -> bool:
        return self.status != PASS


def _fmt(x: float | None, unit: str = "") -> str:
    if x is None:
        return "-"
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    s = f"{x:.4g}"
    return f"{s} {unit}".rstrip()


def evaluate(case_id: str, title: str, family: str, m: Measured,
             ref: Reference | None) -> CaseResult:
    """Compare a measurement with its reference and give the case its status."""
    r = CaseResult(id=case_id, title=title, family=family, status=FAIL, run=dict(m.run),
                   measured=None if m.value is None else float(m.value), figures=list(m.figures),
                   note=m.note, table=m.table)
    if ref is None:
        r.status = MISSING
        r.message = f"no entry {case_id!r} in the references file: no source, no tolerance"
        return r
    r.unit, r.source, r.tolerance, r.why_tolerance = ref.unit, ref.source, ref.tolerance_text(), \
        ref.why_tolerance
    r.kind = ref.kind
    if r.measured is None or not math.isfinite(r.measured):
        r.status = FAIL
        r.message = ("not measured (see the note)" if r.measured is None
                     else f"measured value is {r.measured!r}")
        return r
    x = r.measured
    if ref.compare == "range":
        lo, hi = ref.range
        r.reference = f"[{lo:g}, {hi:g}]"
        mid = 0.5 * (lo + hi)
        r.reference_value = mid
        r.abs_diff = 0.0 if lo <= x <= hi else (x - hi if x > hi else x - lo)
        r.rel_diff = r.abs_diff / abs(mid) if mid != 0 else None
        r.status = PASS if lo - ref.margin <= x <= hi + ref.margin else FAIL
        return r
    refval = m.reference_value if m.reference_value is not None else ref.value
    if refval is None or not math.isfinite(float(refval)):
        r.status = MISSING
        r.message = "the reference value could not be formed (no value in the references file and " \
                    "none computed by the case)"
        return r
    refval = float(refval)
    r.reference_value = refval
    r.reference = _fmt(refval)
    r.abs_diff = x - refval
    r.rel_diff = (x - refval) / abs(refval) if refval != 0 else None
    if ref.compare == "factor":
        ratio = x / refval if refval != 0 else float("nan")
        r.status = PASS if (ratio > 0 and 1.0 / ref.factor <= ratio <= ref.factor) else FAIL
    elif ref.compare == "upper_bound":
        r.status = PASS if x <= refval else FAIL
    elif ref.compare == "lower_bound":
        r.status = PASS if x >= refval else FAIL
    else:
        ok = False
        if ref.abs_tol is not None and abs(x - refval) <= ref.abs_tol:
            ok = True
        if ref.rel_tol is not None and r.rel_diff is not None and abs(r.rel_diff) <= ref.rel_tol:
            ok = True
        r.status = PASS if ok else FAIL
    return r


def error_result(case_id: str, title: str, family: str, exc: BaseException,
                 ref: Reference | None) -> CaseResult:
    msg = f"{type(exc).__name__}: {exc}"
    r = CaseResult(id=case_id, title=title, family=family, status=ERROR, message=msg[:2000])
    if ref is not None:
        r.unit, r.source, r.tolerance, r.kind = ref.unit, ref.source, ref.tolerance_text(), ref.kind
        if ref.value is not None:
            r.reference = _fmt(ref.value)
        elif ref.range is not None:
            r.reference = f"[{ref.range[0]:g}, {ref.range[1]:g}]"
    return r


# --------------------------------------------------------------------------------------------- I/O
def _jsonable(x):
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if hasattr(x, "item") and callable(x.item):      # numpy scalar
        return _jsonable(x.item())
    return x


def write_json(path: Path, results: list[CaseResult], header: dict, base: Path | None = None) -> None:
    """results.json: the header and every case; figure paths relative to ``base`` (the report's
    folder) when given, so the folder can be moved or committed as a whole."""
    cases = []
    for r in results:
        d = asdict(r)
        if base is not None:
            d["figures"] = [os.path.relpath(Path(f), base) for f in r.figures]
        cases.append(d)
    doc = {"header": header, "cases": cases}
    atomic_write_text(path, json.dumps(_jsonable(doc), indent=2) + "\n")


def _run_text(run: dict) -> str:
    if not run:
        return "-"
    return "; ".join(f"`{k}` = {_short(v)}" for k, v in run.items())


def _short(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_short(x) for x in v) + "]"
    return str(v)


def _cell(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def markdown(results: list[CaseResult], header: dict, figure_base: Path, report_dir: Path) -> str:
    """The whole VALIDATION.md text: a summary table, then one section per case."""
    val = [r for r in results if r.kind != "consistency"]
    con = [r for r in results if r.kind == "consistency"]
    counts = {s: sum(r.status == s for r in val) for s in STATUSES}
    L = ["# Validation and reproduction report", ""]
    L.append("Generated by `" + header.get("command", "python -m coupling.validate") + "` on "
             f"{header.get('date_utc', '?')} ({header.get('mode', '?')} mode, "
             f"{header.get('elapsed_s', 0):.0f} s on {header.get('machine', '?')}). "
             "Do not edit by hand: rerun the command.")
    for u in header.get("updates", []):
        L.append("")
        L.append(f"Cases {', '.join(u['cases'])} rerun by `{u['command']}` on {u['date_utc']} "
                 f"({u['elapsed_s']:.0f} s); the others are the run above's.")
    L.append("")
    L.append(f"**{counts[PASS]} of {len(val)} validation cases pass** (" +
             ", ".join(f"{v} {k}" for k, v in counts.items() if v) + "). A case passes only when its "
             "measurement lies within the stated tolerance of a reference with a cited source that the run "
             "did not take as an input; a missing reference or a case that raises counts as a failure. "
             "References, sources and tolerances: `configs/validation/references.yaml`.")
    L.append("")
    if con:
        L.append(f"**{sum(r.status == PASS for r in con)} of {len(con)} consistency checks hold.** A consistency "
                 "check repeats a configured input (a prescribed rope rate), holds by construction (a "
                 "tension-only rope law) or is judged against a band this project chose: it shows that "
                 "the code does what it was set to do, and it is not validation. They are listed apart, "
                 "below the validation table, and marked in their sections.")
        L.append("")
    L.append("Rerun: `python -m coupling.validate` (full sizes; writes this file and `docs/validation/`), "
             "`--quick` (reduced sizes, as in `tests/test_validate.py`), `--cases PREFIX ...` (some cases), "
             "`--scaling-csv runs/scaling/scaling.csv` (case 5 from the scaling study), "
             "`--coupled-run DIR` (case 6 from an existing `coupling.run` folder). Exit status 1 when any "
             "case does not pass.")
    L.append("")
    fam_titles = header.get("families", {})
    for title, rows in (("Validation", val), ("Consistency checks (not validation)", con)):
        if not rows:
            continue
        if con:
            L += [f"## {title}", ""]
        L.append("| id | case | measured | reference | difference | tolerance | status |")
        L.append("|---|---|---|---|---|---|---|")
        for r in rows:
            diff = "-" if r.abs_diff is None else (
                f"{r.abs_diff:+.3g}" + ("" if r.rel_diff is None else f" ({100 * r.rel_diff:+.1f}%)"))
            status = r.status if r.status == PASS else f"**{r.status.upper()}**"
            L.append(f"| [{r.id}](#{_anchor(r.id)}) | {_cell(r.title)} | {_cell(_fmt(r.measured, r.unit))} | "
                     f"{_cell(r.reference or '-')} | {diff} | {_cell(r.tolerance or '-')} | {status} |")
        L.append("")
    fam = None
    shown: set[str] = set()
    for r in results:
        if r.family != fam:
            fam = r.family
            L.append(f"## {fam_titles.get(fam, fam)}")
            L.append("")
            intro = header.get("family_notes", {}).get(fam)
            if intro:
                L.append(intro)
                L.append("")
        L.append(f"### {r.id}")
        L.append("")
        L.append(f"**{r.title}** — " + ("consistency check, not validation — " if r.kind == "consistency" else "")
                 + f"status: **{r.status}**" + (f" ({r.elapsed_s:.1f} s)" if r.elapsed_s else ""))
        L.append("")
        L.append(f"- What was run: {_run_text(r.run)}")
        L.append(f"- Reference: {r.reference or '-'} {r.unit}".rstrip() + (f" — {r.source}" if r.source else ""))
        L.append(f"- Measured: {_fmt(r.measured, r.unit)}")
        if r.abs_diff is not None:
            rel = "" if r.rel_diff is None else f", relative {100 * r.rel_diff:+.2f}%"
            L.append(f"- Difference: absolute {r.abs_diff:+.4g} {r.unit}{rel}".rstrip())
        L.append(f"- Tolerance: {r.tolerance or '-'}" + (f" ({r.why_tolerance})" if r.why_tolerance else ""))
        if r.message:
            L.append(f"- Message: `{_cell(r.message)}`")
        if r.note:
            L.append(f"- Note: {r.note}")
        if r.table:
            L.append("")
            L.append(r.table)
        new, again = [], []
        for fpath in r.figures:                  # each figure is drawn once, then linked
            rel = os.path.relpath(Path(fpath), report_dir)
            (again if rel in shown else new).append(rel)
            shown.add(rel)
        if again:
            L.append("- Figures (shown above): " + ", ".join(f"[{Path(x).name}]({x})" for x in again))
        for rel in new:
            L.append("")
            L.append(f"![{r.id}]({rel})")
        L.append("")
    return "\n".join(L) + "\n"


def _anchor(case_id: str) -> str:
    return "".join(c for c in case_id.lower() if c.isalnum() or c in "-_ ").replace(" ", "-")

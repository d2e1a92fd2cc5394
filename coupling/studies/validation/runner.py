"""The case registry and the loop that runs every case, turning exceptions into ``error`` results.

A case family module registers groups with :func:`case_group`: one function that runs one
simulation and returns a :class:`~coupling.studies.validation.report.Measured` for each case id it declared.
Declaring the ids up front is what lets the report list every case even when its group raises.
"""
from __future__ import annotations

import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from coupling.studies.validation.report import ERROR, CaseResult, Measured, Reference, error_result, evaluate


@dataclass
class Context:
    """What every case sees: mode, where figures go, scratch space, options and shared values."""

    quick: bool
    fig_dir: Path
    work_dir: Path
    options: dict[str, Any] = field(default_factory=dict)
    shared: dict[str, Any] = field(default_factory=dict)   # values one family passes to a later one
    log: Callable[[str], None] = print


@dataclass(frozen=True)
class CaseGroup:
    family: str
    name: str
    cases: tuple[tuple[str, str], ...]      # (case id, title)
    fn: Callable[[Context], dict[str, Measured]]


_REGISTRY: list[CaseGroup] = []


def case_group(family: str, cases: list[tuple[str, str]]):
    def deco(fn):
        _REGISTRY.append(CaseGroup(family=family, name=fn.__name__, cases=tuple(cases), fn=fn))
        return fn
    return deco


def registry() -> list[CaseGroup]:
    from coupling.studies.validation import paper
    from coupling.studies.validation import contact
    from coupling.studies.validation import granular
    from coupling.studies.validation import cutting
    from coupling.studies.validation import cutting_material  # noqa: F401
    from coupling.studies.validation import convergence
    from coupling.studies.validation import coupled  # noqa: F401  (registers)
    from coupling.studies.validation import physical  # noqa: F401
    from coupling.studies.validation import calibration  # noqa: F401
    return list(_REGISTRY)


def all_case_ids() -> list[str]:
    return [cid for g in registry() for cid, _ in g.cases]


def run_cases(ctx: Context, refs: dict[str, Reference], select: list[str] | None = None,
              groups: list[CaseGroup] | None = None) -> list[CaseResult]:
    """Run every registered group (or ``groups``), or those with a case id, group name or family
    starting with one of ``select``; a group that raises gives an ``error`` result for each of its
    cases and the run goes on."""
    out: list[CaseResult] = []
    for g in (registry() if groups is None else groups):
        if select and not any(cid.startswith(s) or g.name == s or g.family == s
                              for cid, _ in g.cases for s in select):
            continue
        ctx.log(f"[validate] {g.family}.{g.name}: {', '.join(c for c, _ in g.cases)}")
        t0 = time.perf_counter()
        try:
            measured = g.fn(ctx)
            exc = None
        except Exception as e:  # noqa: BLE001  (a case that raises is reported, not fatal)
            measured, exc = {}, e
            ctx.log(traceback.format_exc())
        dt = time.perf_counter() - t0
        for cid, title in g.cases:
            try:
                r = _result(cid, title, g, measured, exc, refs)
            except Exception as e:  # noqa: BLE001  (a malformed result must not stop the report)
                r = CaseResult(id=cid, title=title, family=g.family, status=ERROR,
                               message=f"while evaluating: {type(e).__name__}: {e}")
            r.elapsed_s = dt / len(g.cases)
            out.append(r)
            ctx.log(f"[validate]   {cid}: {r.status}"
                    + (f" (measured {r.measured:.4g} {r.unit}, reference {r.reference})"
                       if r.measured is not None else (f" ({r.message})" if r.message else "")))
    return out


def _result(cid: str, title: str, g: CaseGroup, measured: dict, exc: BaseException | None,
            refs: dict[str, Reference]) -> CaseResult:
    """One case's result: an error if its group raised or gave no (or an exception as) measurement,
    else the measurement compared with its reference."""
    ref = refs.get(cid)
    if exc is not None:
        return error_result(cid, title, g.family, exc, ref)
    if cid not in measured:
        return error_result(cid, title, g.family,
                            RuntimeError(f"group {g.name} returned no measurement for {cid}"), ref)
    m = measured[cid]
    if isinstance(m, BaseException):
        return error_result(cid, title, g.family, m, ref)
    return evaluate(cid, title, g.family, m, ref)

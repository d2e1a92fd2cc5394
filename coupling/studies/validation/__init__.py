"""Validation and reproduction cases behind ``python -m coupling.validate``.

One module per case family: ``paper`` (the seed paper reproduced with the front end alone),
``contact`` (DEM contact physics), ``granular`` (repose, packing), ``cutting`` (blade against McKyes
and Rankine), ``convergence`` (disc-radius halving), ``coupled`` (the coupled bench); ``report``
holds the case-result type, the comparison against a cited reference and the Markdown writer.
"""
from coupling.studies.validation.report import CaseResult, Measured, Reference, evaluate, load_references
from coupling.studies.validation.runner import Context, all_case_ids, run_cases

__all__ = ["CaseResult", "Context", "Measured", "Reference", "all_case_ids", "evaluate",
           "load_references", "run_cases"]

"""Guard rails: the error a tripped flag raises, and the decoding of the kernels' flag word.

The substep and rebuild kernels set bits of ``iaux[FLAG_BITS]`` (:mod:`taichi_dem.layout`) and
leave the disc and partner involved in ``iaux[FLAG_DISC]``, ``iaux[FLAG_OTHER]``; the host stops
the run with a :class:`DEMError` that names what and where.
"""
from __future__ import annotations

from . import layout as L


class DEMError(RuntimeError):
    """A guard rail tripped: overlap beyond the bound, non-finite state, a disc leaving the domain,
    or a capacity overflow.  The message names what and where."""


def describe(flags: int, aux, positions, *, domain, max_overlap_fraction: float, cell_capacity: int,
             max_neighbours_user, max_neighbours: int, max_segments_per_disc: int) -> str:
    """The message for the error bits in ``flags``: ``aux`` is the iaux array (numpy), ``positions``
    the disc centres (N, 2) [m] when the flags were raised, ``domain`` ((xmin, ymin), (xmax, ymax))."""
    i, other = int(aux[L.FLAG_DISC]), int(aux[L.FLAG_OTHER])
    pos = lambda k: positions[k, :2].tolist() if 0 <= k < positions.shape[0] else "?"
    msgs = []
    if flags & L.NONFINITE:
        msgs.append(f"disc {i} has a non-finite position {pos(i)}; the time step may be too large")
    if flags & L.OUTSIDE:
        msgs.append(f"disc {i} at {pos(i)} left the domain {domain.tolist()}; give a larger "
                    "Simulation(domain=((xmin, ymin), (xmax, ymax)))")
    if flags & L.OVERLAP:
        what = f"disc {other}" if other >= 0 else f"segment {-1 - other}"
        msgs.append(f"disc {i} at {pos(i)} overlaps {what} by more than max_overlap_fraction="
                    f"{max_overlap_fraction} of the smaller radius")
    if flags & L.CELL_OVERFLOW:
        msgs.append(f"cell {int(aux[L.FLAG_CELL])} holds {i} discs, more than cell_capacity={cell_capacity}; "
                    "pass a larger cell_capacity (or None: no limit)")
    if flags & L.NBR_OVERFLOW:
        if max_neighbours_user:
            msgs.append(f"disc {i} at {pos(i)} has {other} neighbours, more than max_neighbours="
                        f"{max_neighbours}; pass a larger max_neighbours (or None: grown as needed)")
        else:
            msgs.append(f"disc {i} at {pos(i)} has {other} neighbours, more than the engine's "
                        f"{L.NBR_CAP}; use a narrower radius range")
    if flags & L.SEG_OVERFLOW:
        msgs.append(f"disc {i} at {pos(i)} is near {other} segments, more than "
                    f"max_segments_per_disc={max_segments_per_disc}; pass a larger max_segments_per_disc")
    return "; ".join(msgs)

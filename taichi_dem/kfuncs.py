"""Small ``ti.func`` helpers shared by the neighbour rebuild (:mod:`.neighbours`) and the substep
(:mod:`.kernels`): packed-int reads, guard-rail flags, the closest point of a segment and a disc's
wall-table row.  No kernel here; nothing compiles until a kernel uses them.
"""
import taichi as ti

from . import layout as L


@ti.func
def _i(geo: ti.template(), k):
    return ti.cast(geo[k], ti.i32)

@ti.func
def _set_flag(iaux: ti.template(), bit, disc, other):
    ti.atomic_or(iaux[L.FLAG_BITS], bit)
    iaux[L.FLAG_DISC] = disc
    iaux[L.FLAG_OTHER] = other

@ti.func
def _closest_on_segment(px, py, ax, ay, bx, by):
    """Closest point of segment a-b to p; returns (cx, cy, u) with u in [0, 1] along a->b."""
    ex = bx - ax
    ey = by - ay
    l2 = ex * ex + ey * ey
    u = 0.0
    if l2 > 0.0:
        u = ((px - ax) * ex + (py - ay) * ey) / l2
        u = ti.min(ti.max(u, 0.0), 1.0)
    return ax + u * ex, ay + u * ey, u

@ti.func
def _wall_row(nbr: ti.template(), wnbr: ti.template(), i, maxn):
    """Disc i's wall-table row (-1: no segment near) and the number of segments listed in it."""
    ws = nbr[i, maxn + 1]
    ns = 0
    if ws >= 0:
        ns = wnbr[ws, 0]
    return ws, ns

"""Diagnostic reductions over the state: the energy ledger (kinetic, gravity potential, elastic in
the contact springs, dissipated), for checks and the coupled run's bed-energy columns."""
import taichi as ti

from . import layout as L
from .params import BRIDGE_DECAY
from .kfuncs import _closest_on_segment, _i, _wall_row

nd = ti.types.ndarray()


@ti.kernel
def energies(state: nd, nbr: nd, hist: nd, wnbr: nd, whist: nd, geo: nd, eacc: nd, out: nd,
             cof: nd, clump: nd, n: ti.i32, rolling: ti.template(), clumps: ti.template(),
             bonds: ti.template()):
    """out = [kinetic, gravity potential (-m g.x), elastic in contacts, dissipated] in J.  The
    contacts' energy holds the cohesion's potential too: -F0 delta for the pull F0 = cohesion_N in
    contact, and with bridges (cohesion_range_m > 0) minus the work left to rupture,
    -bridge_energy_J(s) across a gap s and -bridge_energy_J(0) - F0 delta in contact (a bridge's
    forming puts that well's depth into the dissipated energy, kernels._disc_pairs).  With
    ``bonds`` a bonded pair apart holds 1/2 (k_n delta^2 + k_t xi^2) too.  With
    ``clumps`` a member's own kinetic and potential energy are left out and each clump's counted
    instead: 1/2 M v^2 + 1/2 I omega^2 and -M g.X (``cof``: each disc's clump, -1 free)."""
    hw = ti.static(L.hist_width(rolling, bonds))
    maxn = _i(geo, L.MAXN)
    os_ = _i(geo, L.OS)
    gx = geo[L.GX]
    gy = geo[L.GY]
    coh = geo[L.COH]
    crange = geo[L.CRANGE]
    lam = crange / BRIDGE_DECAY                       # m (divides only if > 0)
    tail = ti.exp(-BRIDGE_DECAY)                      # the pull at rupture / F0
    for q in range(4):
        out[q] = 0.0
    for i in range(n):
        m = state[i, L.SM]
        ri = state[i, L.SR]
        v2 = state[i, L.SVX] ** 2 + state[i, L.SVY] ** 2
        w = state[i, L.SW]
        ek = 0.5 * m * v2 + 0.5 * (0.5 * m * ri * ri) * w * w        # I = m r^2 / 2
        ep = -m * (gx * state[i, L.SX] + gy * state[i, L.SY])
        el = 0.0
        for k in range(nbr[i, 0]):
            j = nbr[i, 1 + k]
            dx = state[j, L.SX] - state[i, L.SX]
            dy = state[j, L.SY] - state[i, L.SY]
            rs = ri + state[j, L.SR]
            d2 = dx * dx + dy * dy
            if j > i and d2 < rs * rs:
                delta = rs - ti.sqrt(d2)
                xi = hist[i, hw * k]           # the lower id's slot always holds the spring
                el += 0.5 * (geo[L.K_N] * delta * delta + geo[L.K_T] * xi * xi) - coh * delta   # J
                if crange > 0.0:
                    el -= coh * lam * (1.0 - tail)                 # the bridge's well, J
            elif ti.static(bonds) and j > i and hist[i, hw * k + hw - 1] != 0.0:
                delta = rs - ti.sqrt(d2)           # < 0: a bond in tension, m
                xi = hist[i, hw * k]
                el += 0.5 * (geo[L.K_N] * delta * delta + geo[L.K_T] * xi * xi)   # J
            elif j > i and crange > 0.0:
                if hist[i, hw * k] > 0.5 * L.BRIDGED and d2 < (rs + crange) * (rs + crange):
                    s = ti.sqrt(d2) - rs                            # gap, m
                    el -= coh * lam * (ti.exp(-s / lam) - tail)     # -bridge_energy_J(s), J
        ws, ns = _wall_row(nbr, wnbr, i, maxn)
        for k in range(ns):
            s = wnbr[ws, 1 + k]
            g = os_ + L.SEG_W * s
            cx, cy, u = _closest_on_segment(state[i, L.SX], state[i, L.SY], geo[g], geo[g + 1],
                                            geo[g + 2], geo[g + 3])
            d2 = (cx - state[i, L.SX]) ** 2 + (cy - state[i, L.SY]) ** 2
            fx = whist[ws, L.HS_W * k + 2]
            fy = whist[ws, L.HS_W * k + 3]
            if d2 < ri * ri and (fx != 0.0 or fy != 0.0):
                delta = ri - ti.sqrt(d2)
                xi = whist[ws, L.HS_W * k]
                el += 0.5 * (geo[L.WALL + L.K_N] * delta * delta + geo[L.WALL + L.K_T] * xi * xi) \
                    - geo[L.WALL + L.COH] * delta
        if ti.static(clumps):
            if cof[i] >= 0:
                ek = 0.0
                ep = 0.0
        out[0] += ek
        out[1] += ep
        out[2] += el
        out[3] += eacc[i]
    if ti.static(clumps):
        for c in range(clump.shape[0]):
            m = clump[c, L.CM]
            v2 = clump[c, L.CVX] ** 2 + clump[c, L.CVY] ** 2
            out[0] += 0.5 * m * v2 + 0.5 * clump[c, L.CI] * clump[c, L.CW] ** 2     # J
            out[1] += -m * (gx * clump[c, L.CX] + gy * clump[c, L.CY])

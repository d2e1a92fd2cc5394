"""Neighbour kernels: linked cells -> each disc's sorted Verlet list (with its contact history
carried across), the wall-contact table of the discs near segments, and the row widening and
history mirroring a growth or a load needs.

Every kernel takes ``ti.types.ndarray()`` arguments (compiled once per dtype); layout: see
:mod:`taichi_dem.layout`.
"""
import taichi as ti

from . import layout as L
from .kfuncs import _closest_on_segment, _i, _set_flag

nd = ti.types.ndarray()


@ti.func
def _segment_near(geo: ti.template(), g, x, y, rc):
    """Is disc centre (x, y) within rc of segment g (packed at geo[g:g+4])?"""
    ax = geo[g]
    ay = geo[g + 1]
    bx = geo[g + 2]
    by = geo[g + 3]
    near = False
    if (x > ti.min(ax, bx) - rc and x < ti.max(ax, bx) + rc and
            y > ti.min(ay, by) - rc and y < ti.max(ay, by) + rc):
        qx, qy, u = _closest_on_segment(x, y, ax, ay, bx, by)
        near = (qx - x) ** 2 + (qy - y) ** 2 < rc * rc
    return near

@ti.func
def _body_boxes(geo: ti.template()):
    """Serial: every body's bounding box of its segments (world, m) into its geo slots."""
    ob = _i(geo, L.OB)
    os_ = _i(geo, L.OS)
    ti.loop_config(serialize=True)
    for b in range(_i(geo, L.NBODY)):
        gb = ob + L.BODY_W * b
        x0 = 1e30
        y0 = 1e30
        x1 = -1e30
        y1 = -1e30
        for s in range(_i(geo, gb + L.BS0), _i(geo, gb + L.BS1)):
            g = os_ + L.SEG_W * s
            for e in ti.static(range(2)):
                x0 = ti.min(x0, geo[g + 2 * e])
                x1 = ti.max(x1, geo[g + 2 * e])
                y0 = ti.min(y0, geo[g + 1 + 2 * e])
                y1 = ti.max(y1, geo[g + 1 + 2 * e])
        geo[gb + L.BXMIN] = x0
        geo[gb + L.BYMIN] = y0
        geo[gb + L.BXMAX] = x1
        geo[gb + L.BYMAX] = y1

@ti.func
def _body_near(geo: ti.template(), gb, x, y, rc):
    """Is (x, y) within rc of body gb's bounding box (written by _body_boxes)?"""
    return (x > geo[gb + L.BXMIN] - rc and x < geo[gb + L.BXMAX] + rc and
            y > geo[gb + L.BYMIN] - rc and y < geo[gb + L.BYMAX] + rc)

@ti.func
def _near_segments(geo: ti.template(), x, y, rc, wnbr: ti.template(), a, write: ti.template()):
    """Number of segments within rc of (x, y), in index order; with ``write`` the first MAXS of
    them also go to wall-table row a.  A body's segments are tested only when its box is near (most
    discs are far from every body but the floor and side walls)."""
    ob = _i(geo, L.OB)
    os_ = _i(geo, L.OS)
    maxs = _i(geo, L.MAXS)
    cnt = 0
    for b in range(_i(geo, L.NBODY)):
        gb = ob + L.BODY_W * b
        if _body_near(geo, gb, x, y, rc):
            for s in range(_i(geo, gb + L.BS0), _i(geo, gb + L.BS1)):
                if _segment_near(geo, os_ + L.SEG_W * s, x, y, rc):
                    if ti.static(write):
                        if cnt < maxs:
                            wnbr[a, 1 + cnt] = s
                    cnt += 1
    return cnt

@ti.func
def _mark_near(geo: ti.template(), iaux: ti.template(), wlist: ti.template(), wnbr: ti.template(), i,
               x, y, rc):
    """Disc i's count of segments within rc into wlist[1 + i] (its wall-table row is made from
    it), flagging SEG_OVERFLOW beyond MAXS."""
    scnt = _near_segments(geo, x, y, rc, wnbr, 0, False)
    if scnt > _i(geo, L.MAXS):
        _set_flag(iaux, L.SEG_OVERFLOW, i, scnt)
    wlist[1 + i] = scnt

@ti.func
def _ref_displacement(state: ti.template(), props: ti.template(), i):
    """Disc i's displacement since its position at the last full rebuild (props PXR, PYR) [m]."""
    return ti.sqrt((state[i, L.SX] - props[i, L.PXR]) ** 2 + (state[i, L.SY] - props[i, L.PYR]) ** 2)

@ti.func
def _wall_table(state: ti.template(), props: ti.template(), cells: ti.template(), nbr: ti.template(),
                wnbr_old: ti.template(), whist_old: ti.template(), wnbr_new: ti.template(),
                whist_new: ti.template(), geo: ti.template(), iaux: ti.template(), wlist: ti.template(),
                n, nc):
    """The wall table from the per-disc counts in wlist[1 + i] and the old rows in
    cells[nc + n + i]: one row per disc with segments within r_i + skin + e_i, e_i = the disc's
    displacement since its reference position (props PXR, PYR; 0 right after a full rebuild), with the
    history of each (disc, segment) pair carried over from the old table.  A disc moves at most
    skin/2 from its reference before a full rebuild and a body at most skin/2 before the next table,
    so no contact is missed (see Simulation.step)."""
    maxn = _i(geo, L.MAXN)
    maxs = _i(geo, L.MAXS)
    skin = geo[L.SKIN]
    wcap = wnbr_new.shape[0]
    # compact list of discs near segments, in disc order (serial: deterministic wall-table rows);
    # in place, since the write index never passes the read index
    # (counted first: on a WALL_OVERFLOW nothing is changed, so the call can be repeated)
    ti.loop_config(serialize=True)
    for _ in range(1):
        w = 0
        for i in range(n):
            if wlist[1 + i] > 0:
                w += 1
        if w > wcap:
            ti.atomic_or(iaux[L.FLAG_BITS], L.WALL_OVERFLOW)
            wlist[0] = w
        elif iaux[L.FLAG_BITS] & L.ERRORS == 0:
            w = 0
            for i in range(n):
                if wlist[1 + i] > 0:
                    wlist[1 + w] = i
                    w += 1
                else:
                    nbr[i, maxn + 1] = -1
            wlist[0] = w
            iaux[L.WALL_ROWS] = w
    for a in range(wlist[0]):
        if iaux[L.FLAG_BITS] & (L.ERRORS | L.WALL_OVERFLOW) == 0:
            i = wlist[1 + a]
            nbr[i, maxn + 1] = a
            rc = state[i, L.SR] + skin + _ref_displacement(state, props, i)
            scnt = ti.min(_near_segments(geo, state[i, L.SX], state[i, L.SY], rc, wnbr_new, a, True), maxs)
            wnbr_new[a, 0] = scnt
            so = cells[nc + n + i]               # this disc's row in the old table, -1 if none
            sold = 0
            if so >= 0 and so < wnbr_old.shape[0]:
                sold = wnbr_old[so, 0]
            for k in range(scnt):
                s = wnbr_new[a, 1 + k]
                for q in ti.static(range(L.HS_W)):
                    whist_new[a, L.HS_W * k + q] = 0.0
                for b in range(sold):
                    if wnbr_old[so, 1 + b] == s:     # history and last force/contact point
                        for q in ti.static(range(L.HS_W)):
                            whist_new[a, L.HS_W * k + q] = whist_old[so, L.HS_W * b + q]

@ti.kernel
def rebuild(state: nd, props: nd, cells: nd, nbr: nd, hist: nd, wnbr_old: nd, whist_old: nd,
            wnbr_new: nd, whist_new: nd, geo: nd, iaux: nd, wlist: nd, cof: nd, n: ti.i32,
            rolling: ti.template(), clumps: ti.template(), bonds: ti.template()) -> ti.i32:
    """Linked cells (cell >= largest diameter + skin, discs counting-sorted by cell), then each
    disc's sorted Verlet list of partners within r_i + r_j + skin, and a wall-table row for each
    disc with segments within r_i + skin, carrying the tangential and rolling history across by
    matching partner ids.  A disc's list and history are rebuilt in place (each disc reads only its
    own old row, copied first into a local array of NBR_CAP slots), so they are not double-buffered;
    the small wall table is.  With ``bonds`` each slot's last float is its bond flag, carried too.

    With ``clumps``, ``cof`` (N,) gives each disc's clump (-1: free) and two members of one clump
    are never listed (a clump is rigid: its members do not touch each other).

    Returns flags | (number of discs near segments << 8); WALL_OVERFLOW asks the host for a larger
    wall table (nothing is written to it then) and to call again."""
    hw = ti.static(L.hist_width(rolling, bonds))
    ncx = _i(geo, L.NCX)
    ncy = _i(geo, L.NCY)
    cap = _i(geo, L.CELLCAP)                 # 0: no limit
    maxn = _i(geo, L.MAXN)
    xmin = geo[L.XMIN]
    ymin = geo[L.YMIN]
    xmax = geo[L.XMAX]
    ymax = geo[L.YMAX]
    cell = geo[L.CELL]
    skin = geo[L.SKIN]
    iaux[L.FLAG_BITS] = 0
    iaux[L.FLAG_NEED] = 0
    nc = ncx * ncy
    _body_boxes(geo)
    # counting sort of the discs by cell: cells = [end of each cell (nc)][disc ids by cell (n)]
    # [cell of each disc (n)]; cell c holds ids[cells[c-1] (0 for c = 0) .. cells[c])
    for c in range(nc):
        cells[c] = 0
    for i in range(n):
        x = state[i, L.SX]
        y = state[i, L.SY]
        finite = (x == x) and (y == y) and ti.abs(x) < 1e30 and ti.abs(y) < 1e30
        c = -1
        if not finite:
            _set_flag(iaux, L.NONFINITE, i, -1)
        elif x < xmin or x > xmax or y < ymin or y > ymax:
            _set_flag(iaux, L.OUTSIDE, i, -1)
        else:
            cx = ti.min(ti.cast(ti.floor((x - xmin) / cell), ti.i32), ncx - 1)
            cy = ti.min(ti.cast(ti.floor((y - ymin) / cell), ti.i32), ncy - 1)
            c = cy * ncx + cx
            ti.atomic_add(cells[c], 1)
        cells[nc + n + i] = c
        props[i, L.PXR] = x
        props[i, L.PYR] = y
    ti.loop_config(serialize=True)
    for _ in range(1):                       # exclusive prefix sum: cells[c] = start of cell c
        run = 0
        for c in range(nc):
            m = cells[c]
            if cap > 0 and m > cap:
                ti.atomic_or(iaux[L.FLAG_BITS], L.CELL_OVERFLOW)
                iaux[L.FLAG_CELL] = c
                iaux[L.FLAG_DISC] = m
            cells[c] = run
            run += m
    for i in range(n):                       # scatter; cells[c] moves on to the end of cell c
        c = cells[nc + n + i]
        if c >= 0:
            slot = ti.atomic_add(cells[c], 1)
            cells[nc + slot] = i
    for i in range(n):
        wlist[1 + i] = 0
        cells[nc + n + i] = nbr[i, maxn + 1]        # the old wall slot, read again below
        if iaux[L.FLAG_BITS] & L.ERRORS == 0:
            nold = nbr[i, 0]
            ids_old = ti.Vector([0] * L.NBR_CAP, dt=ti.i32)
            h_old = ti.Vector([0.0] * (L.NBR_CAP * hw))
            for b in range(nold):
                ids_old[b] = nbr[i, 1 + b]
                for q in ti.static(range(hw)):
                    h_old[hw * b + q] = hist[i, hw * b + q]
            x = state[i, L.SX]
            y = state[i, L.SY]
            ri = state[i, L.SR]
            cx = ti.min(ti.cast(ti.floor((x - xmin) / cell), ti.i32), ncx - 1)
            cy = ti.min(ti.cast(ti.floor((y - ymin) / cell), ti.i32), ncy - 1)
            cnt = 0
            for dyc in range(-1, 2):
                for dxc in range(-1, 2):
                    qx = cx + dxc
                    qy = cy + dyc
                    if qx >= 0 and qx < ncx and qy >= 0 and qy < ncy:
                        c = qy * ncx + qx
                        k0 = 0
                        if c > 0:
                            k0 = cells[c - 1]
                        for k in range(k0, cells[c]):
                            j = cells[nc + k]
                            other = j != i
                            if ti.static(clumps):
                                other = other and (cof[i] < 0 or cof[j] != cof[i])
                            if other:
                                dx = state[j, L.SX] - x
                                dy = state[j, L.SY] - y
                                rc = ri + state[j, L.SR] + skin
                                if dx * dx + dy * dy < rc * rc:
                                    if cnt < maxn:
                                        nbr[i, 1 + cnt] = j
                                    cnt += 1
            if cnt > maxn:
                # the row is left as it was (its old ids put back; the history is untouched), so
                # the host may widen the rows and list again (Simulation._list_walls)
                _set_flag(iaux, L.NBR_OVERFLOW, i, cnt)
                ti.atomic_max(iaux[L.FLAG_NEED], cnt)
                for b in range(nold):
                    nbr[i, 1 + b] = ids_old[b]
                cnt = -1
            # insertion sort: a deterministic order makes force sums reproducible
            for a in range(1, cnt):
                v = nbr[i, 1 + a]
                b = a - 1
                while b >= 0 and nbr[i, 1 + b] > v:
                    nbr[i, 2 + b] = nbr[i, 1 + b]
                    b -= 1
                nbr[i, 2 + b] = v
            if cnt >= 0:
                nbr[i, 0] = cnt
            # carry history: match partner ids in the old list
            for a in range(cnt):
                j = nbr[i, 1 + a]
                for q in ti.static(range(hw)):
                    hist[i, hw * a + q] = 0.0
                for b in range(nold):
                    if ids_old[b] == j:
                        for q in ti.static(range(hw)):
                            hist[i, hw * a + q] = h_old[hw * b + q]
            # segments near the disc: counted here, listed in the wall table below
            if cnt >= 0:
                _mark_near(geo, iaux, wlist, wnbr_new, i, x, y, ri + skin)
    _wall_table(state, props, cells, nbr, wnbr_old, whist_old, wnbr_new, whist_new, geo, iaux, wlist,
                n, nc)
    return iaux[L.FLAG_BITS] | (wlist[0] << 8)

@ti.kernel
def rebuild_walls(state: nd, props: nd, cells: nd, nbr: nd, wnbr_old: nd, whist_old: nd,
                  wnbr_new: nd, whist_new: nd, geo: nd, iaux: nd, wlist: nd, n: ti.i32) -> ti.i32:
    """The wall table alone, for a body that moved half the skin while the discs' own lists are
    still valid (the host calls it with no flag pending).  Cutoff r_i + skin + e_i (see
    _wall_table); returns flags | (discs near segments << 8) like :func:`rebuild`."""
    maxn = _i(geo, L.MAXN)
    skin = geo[L.SKIN]
    nc = _i(geo, L.NCX) * _i(geo, L.NCY)
    iaux[L.FLAG_BITS] = 0
    _body_boxes(geo)
    for i in range(n):
        cells[nc + n + i] = nbr[i, maxn + 1]        # the old wall slot
        _mark_near(geo, iaux, wlist, wnbr_new, i, state[i, L.SX], state[i, L.SY],
                   state[i, L.SR] + skin + _ref_displacement(state, props, i))
    _wall_table(state, props, cells, nbr, wnbr_old, whist_old, wnbr_new, whist_new, geo, iaux, wlist,
                n, nc)
    return iaux[L.FLAG_BITS] | (wlist[0] << 8)

@ti.kernel
def widen_rows(nbr: nd, hist: nd, nbr_new: nd, hist_new: nd, n: ti.i32, maxn: ti.i32,
               maxn_new: ti.i32, rolling: ti.template(), bonds: ti.template()):
    """Copy the neighbour rows and their history into rows of maxn_new >= maxn slots (the wall
    slot moves to the end of the wider row; new slots are zero)."""
    hw = ti.static(L.hist_width(rolling, bonds))
    for i in range(n):
        for k in range(maxn_new + 2):
            nbr_new[i, k] = 0
        for k in range(hw * maxn_new):
            hist_new[i, k] = 0.0
        for k in range(maxn + 1):
            nbr_new[i, k] = nbr[i, k]
        nbr_new[i, maxn_new + 1] = nbr[i, maxn + 1]
        for k in range(hw * maxn):
            hist_new[i, k] = hist[i, k]

@ti.kernel
def mirror_history(nbr: nd, hist: nd, n: ti.i32, rolling: ti.template(), bonds: ti.template()):
    """Copy each pair's history from the lower id's slot into the higher id's (the spring xi is
    the same seen from either disc, the rolling moment opposite: contact.linear_law's signs), so
    that both slots hold it whatever block size the saving run used.  Only higher ids' slots for
    lower partners are written, only lower ids' slots for higher partners read: no race."""
    hw = ti.static(L.hist_width(rolling, bonds))
    for i in range(n):
        for k in range(nbr[i, 0]):
            j = nbr[i, 1 + k]
            if j < i:
                for b in range(nbr[j, 0]):
                    if nbr[j, 1 + b] == i:
                        hist[i, hw * k] = hist[j, hw * b]
                        if ti.static(rolling):
                            hist[i, hw * k + 1] = -hist[j, hw * b + 1]
                        if ti.static(bonds):
                            hist[i, hw * k + hw - 1] = hist[j, hw * b + hw - 1]   # the bond flag

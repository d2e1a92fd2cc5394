"""Taichi kernels: neighbour rebuild (linked cells -> Verlet lists), the fused force+integrate
substep, body pose updates and the reductions (wrench, energies).

Every kernel takes ``ti.types.ndarray()`` arguments, so it compiles once per dtype and is reused by
every Simulation in a process whatever its size.  Layout: see :mod:`taichi_dem.layout`.
"""
import taichi as ti

from . import layout as L
from .contact import linear_law

nd = ti.types.ndarray()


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
def _wall_row(nbr: ti.template(), wnbr: ti.template(), i, maxn):
    """Disc i's wall-table row (-1: no segment near) and the number of segments listed in it."""
    ws = nbr[i, maxn + 1]
    ns = 0
    if ws >= 0:
        ns = wnbr[ws, 0]
    return ws, ns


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
            wnbr_new: nd, whist_new: nd, geo: nd, iaux: nd, wlist: nd, n: ti.i32,
            rolling: ti.template()) -> ti.i32:
    """Linked cells (cell >= largest diameter + skin, discs counting-sorted by cell), then each
    disc's sorted Verlet list of partners within r_i + r_j + skin, and a wall-table row for each
    disc with segments within r_i + skin, carrying the tangential and rolling history across by
    matching partner ids.  A disc's list and history are rebuilt in place (each disc reads only its
    own old row, copied first into a local array of NBR_CAP slots), so they are not double-buffered;
    the small wall table is.

    Returns flags | (number of discs near segments << 8); WALL_OVERFLOW asks the host for a larger
    wall table (nothing is written to it then) and to call again."""
    hw = ti.static(L.hist_width(rolling))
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
                            if j != i:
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


@ti.func
def _apply_pose(geo: ti.template(), b, x, y, c, s, vx, vy, w):
    """Serial: body b's pose (b < 0: none), world = R(angle) local + (x, y); c, s = cos, sin of
    the angle [m, m/s, rad/s]."""
    if b >= 0:
        gb = _i(geo, L.OB) + L.BODY_W * b
        geo[gb + L.BX] = x
        geo[gb + L.BY] = y
        geo[gb + L.BVX] = vx
        geo[gb + L.BVY] = vy
        geo[gb + L.BW] = w
        os_ = _i(geo, L.OS)
        for k in range(_i(geo, gb + L.BS0), _i(geo, gb + L.BS1)):
            g = os_ + L.SEG_W * k
            for e in ti.static(range(2)):
                lx = geo[g + 4 + 2 * e]
                ly = geo[g + 5 + 2 * e]
                geo[g + 2 * e] = c * lx - s * ly + x
                geo[g + 1 + 2 * e] = s * lx + c * ly + y


@ti.func
def _integrate(src: ti.template(), dst: ti.template(), props: ti.template(), iaux: ti.template(),
               eacc: ti.template(), i, fx, fy, tq, fsum, dt, gx, gy, damp, thr2,
               energy: ti.template()):
    """Disc i's semi-implicit Euler step from ``src`` into ``dst`` under force (fx, fy) [N] and
    torque tq [N m]: v(t+dt) = v + a(t) dt, x(t+dt) = x + v(t+dt) dt; flags a rebuild when the disc
    has moved more than sqrt(thr2) since the last one."""
    xi_ = src[i, L.SX]
    yi = src[i, L.SY]
    ri = src[i, L.SR]
    mi = src[i, L.SM]
    vx = src[i, L.SVX] + (fx * props[i, L.PIM] + gx) * dt
    vy = src[i, L.SVY] + (fy * props[i, L.PIM] + gy) * dt
    w = src[i, L.SW] + tq * props[i, L.PII] * dt
    if damp > 0.0:
        # background drag -gamma m v (bed preparation), implicit: v / (1 + gamma dt)
        f = 1.0 / (1.0 + damp * dt)
        if ti.static(energy):
            eacc[i] += 0.5 * mi * (vx * vx + vy * vy) * (1.0 - f * f) \
                + 0.25 * mi * ri * ri * w * w * (1.0 - f * f)      # KE removed, J (I = m r^2/2)
        vx *= f
        vy *= f
        w *= f
    x = xi_ + vx * dt
    y = yi + vy * dt
    dst[i, L.SX] = x
    dst[i, L.SY] = y
    dst[i, L.SVX] = vx
    dst[i, L.SVY] = vy
    dst[i, L.SW] = w
    dst[i, L.SR] = ri
    dst[i, L.SM] = mi
    dst[i, L.SF] = fsum
    ddx = x - props[i, L.PXR]
    ddy = y - props[i, L.PYR]
    if not (ddx * ddx + ddy * ddy <= thr2):     # also true for NaN
        ti.atomic_or(iaux[L.FLAG_BITS], L.REBUILD)


@ti.func
def _substep(src: ti.template(), dst: ti.template(), props: ti.template(), nbr: ti.template(),
             hist: ti.template(), wnbr: ti.template(), whist: ti.template(), geo: ti.template(),
             iaux: ti.template(), eacc: ti.template(), tagacc: ti.template(), ring: ti.template(),
             n, thr2, rolling: ti.template(), energy: ti.template()):
    """One semi-implicit (symplectic) Euler step: forces at ``src`` state, v += a dt, x += v dt into
    ``dst`` (ping-pong buffers: every disc reads its partners' old state while the new is written).

    Most disc-disc contacts are computed once (Newton's third law), without atomics: the discs are
    cut into blocks of BLK consecutive ids, one thread per block, and a block's discs are taken in
    id order.  A pair inside one block whose ids differ by less than RING (a power of 2) is
    computed by its lower id, which adds the partner's share into slot (partner id mod RING) of the
    block's ring of accumulators; the partner, reached later by the same thread, takes it and
    zeroes the slot.  The ring (RING x 4 floats per block) stays in the core's cache, where a
    per-disc accumulator array would cost a trip to memory per disc.  Any other pair (across two
    blocks, or ids far apart) is computed by both discs, each for itself, as a one-pass scheme
    does.  History: a pair computed once keeps its spring in the lower id's slot, one computed
    twice in both (mirror_history makes both slots agree after a load, whatever blocks the saving
    run used).  With BLK = 1 (non-CPU archs) every pair is computed twice, as a GPU wants.

    ``tagacc`` (n_tags, 3), a host numpy array, receives per segment tag the force of the discs on
    it and its moment about the domain centre (fx N, fy N, m N m): only discs touching a segment
    add to it, so the atomics are few."""
    hw = ti.static(L.hist_width(rolling))
    mx = 0.5 * (geo[L.XMIN] + geo[L.XMAX])
    my = 0.5 * (geo[L.YMIN] + geo[L.YMAX])
    # in a batch, a substep runs only if no earlier one asked for a rebuild (snapshot in FLAG_GO)
    iaux[L.FLAG_GO] = 0
    if iaux[L.FLAG_BITS] == 0:
        iaux[L.FLAG_GO] = 1
        iaux[L.FLAG_DONE] += 1
        for t in range(tagacc.shape[0]):
            tagacc[t, 0] = 0.0
            tagacc[t, 1] = 0.0
            tagacc[t, 2] = 0.0
    dt = geo[L.DT]
    gx = geo[L.GX]
    gy = geo[L.GY]
    maxn = _i(geo, L.MAXN)
    ob = _i(geo, L.OB)
    os_ = _i(geo, L.OS)
    ovl = geo[L.OVL]
    damp = geo[L.DAMP]
    k_n = geo[L.K_N]
    c_n = geo[L.CN]
    k_t = geo[L.K_T]
    c_t = geo[L.CT]
    mu = geo[L.MU]
    mu_r = geo[L.MU_R]
    coh = geo[L.COH]
    clip = _i(geo, L.CLIP)
    wk_n = geo[L.WALL + L.K_N]
    wc_n = geo[L.WALL + L.CN]
    wk_t = geo[L.WALL + L.K_T]
    wc_t = geo[L.WALL + L.CT]
    wmu = geo[L.WALL + L.MU]
    wmu_r = geo[L.WALL + L.MU_R]
    wcoh = geo[L.WALL + L.COH]
    wclip = _i(geo, L.WALL + L.CLIP)
    blk = _i(geo, L.BLK)
    wr = _i(geo, L.RING)                     # ring slots per block (a power of 2)
    # Taichi's CPU backend hands a range-for to its threads in chunks of up to 512 iterations, so a
    # loop over a few blocks would run on one thread: block bk is iteration 512 bk of the loop
    # (single-disc blocks, off the CPU: iteration bk)
    stride = L.BLOCK_STRIDE if blk > 1 else 1
    for t in range(stride * ((n + blk - 1) // blk)):
        if t % stride == 0 and iaux[L.FLAG_GO] != 0:
            bk = t // stride
            i_beg = bk * blk
            i_end = ti.min(n, i_beg + blk)
            r0 = bk * wr
            for i in range(i_beg, i_end):
                xi_ = src[i, L.SX]
                yi = src[i, L.SY]
                vxi = src[i, L.SVX]
                vyi = src[i, L.SVY]
                wi = src[i, L.SW]
                ri = src[i, L.SR]
                mi = src[i, L.SM]
                fx = 0.0
                fy = 0.0
                tq = 0.0
                fsum = 0.0
                ed = 0.0
                nn = nbr[i, 0]
                for k in range(nn):
                    j = nbr[i, 1 + k]
                    # computed once (by the lower id): same block and ids less than RING apart
                    once = j >= i_beg and j < i_end and ti.abs(j - i) < wr
                    if j > i or not once:            # else the lower partner did this pair
                        dx = src[j, L.SX] - xi_
                        dy = src[j, L.SY] - yi
                        rj = src[j, L.SR]
                        rs = ri + rj
                        d2 = dx * dx + dy * dy
                        if d2 < rs * rs:
                            d = ti.sqrt(d2)
                            inv_d = 1.0 / d
                            nx = dx * inv_d
                            ny = dy * inv_d
                            delta = rs - d
                            if delta > ovl * ti.min(ri, rj):
                                _set_flag(iaux, L.OVERLAP, i, j)
                            wj = src[j, L.SW]
                            mj = src[j, L.SM]
                            rvx = vxi - src[j, L.SVX]
                            rvy = vyi - src[j, L.SVY]
                            vn = rvx * nx + rvy * ny
                            vt = -rvx * ny + rvy * nx + wi * ri + wj * rj
                            mr_old = 0.0
                            if ti.static(rolling):
                                mr_old = hist[i, hw * k + 1]
                            fn, ft, xin, mr, mrn, p = linear_law(
                                delta, vn, vt, wi - wj, hist[i, hw * k], mr_old,
                                ti.sqrt(mi * mj / (mi + mj)), ri * rj / rs, dt, k_n, c_n, k_t, c_t, mu,
                                mu_r, coh, clip, rolling)          # sqrt(m_eff), kg^0.5
                            hist[i, hw * k] = xin
                            if ti.static(rolling):
                                hist[i, hw * k + 1] = mrn
                            cfx = -fn * nx - ft * ny          # force on i, N
                            cfy = -fn * ny + ft * nx
                            fx += cfx
                            fy += cfy
                            tq += ri * ft + mr
                            afn = ti.abs(fn)
                            fsum += afn
                            if ti.static(energy):
                                # the pair's dissipation, counted once (by its lower id), J
                                if j > i:
                                    ed += p * dt
                            if once:
                                # on j: -F, and the torque r_j f_t - m_r (the contact point is
                                # -r_j n from j, the rolling couple is opposite), N and N m
                                q = r0 + (j & (wr - 1))
                                ring[q, 0] -= cfx
                                ring[q, 1] -= cfy
                                ring[q, 2] += rj * ft - mr
                                ring[q, 3] += afn
                        else:
                            hist[i, hw * k] = 0.0
                            if ti.static(rolling):
                                hist[i, hw * k + 1] = 0.0
                ws, ns = _wall_row(nbr, wnbr, i, maxn)
                for k in range(ns):
                    s = wnbr[ws, 1 + k]
                    g = os_ + L.SEG_W * s
                    cx, cy, u = _closest_on_segment(xi_, yi, geo[g], geo[g + 1], geo[g + 2], geo[g + 3])
                    q = L.NFLAG + L.SEGI_W * s
                    owned = not ((u <= 0.0 and iaux[q + 2] == 0) or (u >= 1.0 and iaux[q + 3] == 0))
                    dx = cx - xi_
                    dy = cy - yi
                    d2 = dx * dx + dy * dy
                    hk = L.HS_W * k
                    if owned and d2 < ri * ri:
                        d = ti.sqrt(d2)
                        nx = 1.0
                        ny = 0.0
                        if d > 0.0:
                            nx = dx / d
                            ny = dy / d
                        delta = ri - d
                        if delta > ovl * ri:
                            _set_flag(iaux, L.OVERLAP, i, -1 - s)
                        b = iaux[q]
                        gb = ob + L.BODY_W * b
                        wb = geo[gb + L.BW]
                        vbx = geo[gb + L.BVX] - wb * (cy - geo[gb + L.BY])    # v_body + omega x (c - X), m/s
                        vby = geo[gb + L.BVY] + wb * (cx - geo[gb + L.BX])
                        rvx = vxi - vbx
                        rvy = vyi - vby
                        vn = rvx * nx + rvy * ny
                        vt = -rvx * ny + rvy * nx + wi * ri
                        fn, ft, xin, mr, mrn, p = linear_law(
                            delta, vn, vt, wi - wb, whist[ws, hk], whist[ws, hk + 1], ti.sqrt(mi), ri, dt,
                            wk_n, wc_n, wk_t, wc_t, wmu, wmu_r, wcoh, wclip, rolling)
                        whist[ws, hk] = xin
                        if ti.static(rolling):
                            whist[ws, hk + 1] = mrn
                        cfx = -fn * nx - ft * ny
                        cfy = -fn * ny + ft * nx
                        fx += cfx
                        fy += cfy
                        tq += ri * ft + mr
                        fsum += ti.abs(fn)
                        whist[ws, hk + 2] = -cfx          # force on the segment, N
                        whist[ws, hk + 3] = -cfy
                        whist[ws, hk + 4] = cx            # contact point, m
                        whist[ws, hk + 5] = cy
                        tag = iaux[q + 1]
                        ti.atomic_add(tagacc[tag, 0], -cfx)
                        ti.atomic_add(tagacc[tag, 1], -cfy)
                        # moment about the domain centre X: (c - X) x F_on_segment, N m
                        ti.atomic_add(tagacc[tag, 2], -(cx - mx) * cfy + (cy - my) * cfx)
                        if ti.static(energy):
                            ed += p * dt
                            ti.atomic_add(eacc[n + b], (cfx * vbx + cfy * vby) * dt)   # work by body, J
                    else:
                        whist[ws, hk] = 0.0
                        whist[ws, hk + 1] = 0.0
                        whist[ws, hk + 2] = 0.0
                        whist[ws, hk + 3] = 0.0
                # the lower partners' shares (the slot is zero again for id i + RING), then step
                if wr > 1:                           # RING = 1 (BLK = 1): no ring
                    q = r0 + (i & (wr - 1))
                    fx += ring[q, 0]
                    fy += ring[q, 1]
                    tq += ring[q, 2]
                    fsum += ring[q, 3]
                    for c in ti.static(range(4)):
                        ring[q, c] = 0.0
                if ti.static(energy):
                    eacc[i] += ed
                _integrate(src, dst, props, iaux, eacc, i, fx, fy, tq, fsum, dt, gx, gy, damp, thr2,
                           energy)


@ti.kernel
def substep(src: nd, dst: nd, props: nd, nbr: nd, hist: nd, wnbr: nd, whist: nd, geo: nd,
            iaux: nd, eacc: nd, tagacc: nd, ring: nd, n: ti.i32, thr2: ti.f64, rolling: ti.template(),
            energy: ti.template(), pb: ti.i32, px: ti.f64, py: ti.f64, pc: ti.f64, ps: ti.f64,
            pvx: ti.f64, pvy: ti.f64, pw: ti.f64) -> ti.i32:
    """One substep (see :func:`_substep`) after placing body pb (pb < 0: none; the pose rides in the
    launch instead of a kernel of its own); returns flags | (substeps done << 16)."""
    iaux[L.FLAG_DONE] = 0
    _apply_pose(geo, pb, px, py, pc, ps, pvx, pvy, pw)
    _substep(src, dst, props, nbr, hist, wnbr, whist, geo, iaux, eacc, tagacc, ring, n, thr2,
             rolling, energy)
    return iaux[L.FLAG_BITS] | (iaux[L.FLAG_DONE] << 16)


@ti.kernel
def substep4(a: nd, b: nd, props: nd, nbr: nd, hist: nd, wnbr: nd, whist: nd, geo: nd,
             iaux: nd, eacc: nd, tagacc: nd, ring: nd, n: ti.i32, thr2: ti.f64, rolling: ti.template(),
             energy: ti.template(), pb: ti.i32, px: ti.f64, py: ti.f64, pc: ti.f64, ps: ti.f64,
             pvx: ti.f64, pvy: ti.f64, pw: ti.f64) -> ti.i32:
    """Four substeps a->b->a->b->a in one launch (saves the Python and argument cost of three
    launches), after placing body pb as :func:`substep` does; stops early when one asks for a
    rebuild.  iaux[FLAG_DONE] counts those run."""
    iaux[L.FLAG_DONE] = 0
    _apply_pose(geo, pb, px, py, pc, ps, pvx, pvy, pw)
    for k in ti.static(range(4)):
        if ti.static(k % 2 == 0):
            _substep(a, b, props, nbr, hist, wnbr, whist, geo, iaux, eacc, tagacc, ring, n, thr2,
                     rolling, energy)
        else:
            _substep(b, a, props, nbr, hist, wnbr, whist, geo, iaux, eacc, tagacc, ring, n, thr2,
                     rolling, energy)
    return iaux[L.FLAG_BITS] | (iaux[L.FLAG_DONE] << 16)


@ti.kernel
def set_pose(geo: nd, b: ti.i32, x: ti.f64, y: ti.f64, c: ti.f64, s: ti.f64, vx: ti.f64, vy: ti.f64,
             w: ti.f64):
    """Body b's pose on its own (see :func:`_apply_pose`), when it cannot ride in a substep launch."""
    _apply_pose(geo, b, x, y, c, s, vx, vy, w)


@ti.kernel
def wrench(wnbr: nd, whist: nd, iaux: nd, wlist: nd, out: nd, ax: ti.f64, ay: ti.f64):
    """out[tag] = (fx, fy, moment about (ax, ay)) of the discs on every segment tag [N, N m],
    from the forces and contact points stored in the wall table (rows in disc order)."""
    ti.loop_config(serialize=True)
    for t in range(out.shape[0]):
        out[t, 0] = 0.0
        out[t, 1] = 0.0
        out[t, 2] = 0.0
    ti.loop_config(serialize=True)
    for a in range(wlist[0]):
        for k in range(wnbr[a, 0]):
            s = wnbr[a, 1 + k]
            tag = iaux[L.NFLAG + L.SEGI_W * s + 1]
            hk = L.HS_W * k
            fx = whist[a, hk + 2]
            fy = whist[a, hk + 3]
            out[tag, 0] += fx
            out[tag, 1] += fy
            out[tag, 2] += (whist[a, hk + 4] - ax) * fy - (whist[a, hk + 5] - ay) * fx


@ti.kernel
def energies(state: nd, nbr: nd, hist: nd, wnbr: nd, whist: nd, geo: nd, eacc: nd, out: nd,
             n: ti.i32, rolling: ti.template()):
    """out = [kinetic, gravity potential (-m g.x), elastic in contacts, dissipated] in J."""
    hw = ti.static(L.hist_width(rolling))
    maxn = _i(geo, L.MAXN)
    os_ = _i(geo, L.OS)
    gx = geo[L.GX]
    gy = geo[L.GY]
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
                el += 0.5 * (geo[L.K_N] * delta * delta + geo[L.K_T] * xi * xi)   # J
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
                el += 0.5 * (geo[L.WALL + L.K_N] * delta * delta + geo[L.WALL + L.K_T] * xi * xi)
        out[0] += ek
        out[1] += ep
        out[2] += el
        out[3] += eacc[i]


@ti.kernel
def widen_rows(nbr: nd, hist: nd, nbr_new: nd, hist_new: nd, n: ti.i32, maxn: ti.i32,
               maxn_new: ti.i32, rolling: ti.template()):
    """Copy the neighbour rows and their history into rows of maxn_new >= maxn slots (the wall
    slot moves to the end of the wider row; new slots are zero)."""
    hw = ti.static(L.hist_width(rolling))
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
def set_geo(geo: nd, k: ti.i32, v: ti.f64):
    """geo[k] = v (one packed parameter)."""
    geo[k] = v


@ti.kernel
def mirror_history(nbr: nd, hist: nd, n: ti.i32, rolling: ti.template()):
    """Copy each pair's history from the lower id's slot into the higher id's (the spring xi is
    the same seen from either disc, the rolling moment opposite: contact.linear_law's signs), so
    that both slots hold it whatever block size the saving run used.  Only higher ids' slots for
    lower partners are written, only lower ids' slots for higher partners read: no race."""
    hw = ti.static(L.hist_width(rolling))
    for i in range(n):
        for k in range(nbr[i, 0]):
            j = nbr[i, 1 + k]
            if j < i:
                for b in range(nbr[j, 0]):
                    if nbr[j, 1 + b] == i:
                        hist[i, hw * k] = hist[j, hw * b]
                        if ti.static(rolling):
                            hist[i, hw * k + 1] = -hist[j, hw * b + 1]


@ti.kernel
def zero_velocities(state: nd, n: ti.i32):
    """v = 0, omega = 0 for every disc (kinetic-energy quench while preparing a bed)."""
    for i in range(n):
        state[i, L.SVX] = 0.0
        state[i, L.SVY] = 0.0
        state[i, L.SW] = 0.0


@ti.kernel
def touch(a: nd):
    """a[i] += 1 (ints) in parallel: a trivial parallel launch, by which the runtime finds the CPU
    thread pool's workers (taichi_dem.runtime)."""
    for i in range(a.shape[0]):
        a[i] += 1

"""Taichi kernels: the fused force+integrate substep (composed of the per-disc pair pass, wall
pass, ring hand-over and integration, then the per-tag sums) and body pose updates.  The
neighbour kernels live in :mod:`taichi_dem.neighbours`, the energy reduction in
:mod:`taichi_dem.diagnostics` (both re-exported here).

Every kernel takes ``ti.types.ndarray()`` arguments, so it compiles once per dtype and is reused by
every Simulation in a process whatever its size.  Layout: see :mod:`taichi_dem.layout`.
"""
import taichi as ti

from . import layout as L
from .contact import bonded_law, linear_law
from .params import BRIDGE_DECAY
from .kfuncs import _closest_on_segment, _i, _set_flag, _wall_row
from .diagnostics import energies  # noqa: F401 (re-exported: K.energies)
from .neighbours import mirror_history, rebuild, rebuild_walls, widen_rows  # noqa: F401 (K.rebuild etc.)

nd = ti.types.ndarray()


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
def _park_member(dst: ti.template(), i, fx, fy, tq, fsum, ri, mi):
    """Clump member i: its contact force (fx, fy) [N] and torque about its centre tq [N m] wait
    in its new state row (SVX, SVY, SW) for :func:`_integrate_clumps`, which overwrites them."""
    dst[i, L.SVX] = fx
    dst[i, L.SVY] = fy
    dst[i, L.SW] = tq
    dst[i, L.SR] = ri
    dst[i, L.SM] = mi
    dst[i, L.SF] = fsum

@ti.func
def _integrate_clumps(dst: ti.template(), props: ti.template(), iaux: ti.template(),
                      eacc: ti.template(), clump: ti.template(), cmem: ti.template(), dt, gx, gy,
                      damp, thr2, energy: ti.template()):
    """Each clump as one rigid body (Newton-Euler in 2-D), after the pair pass left its members'
    forces in ``dst`` (:func:`_park_member`): F = sum f_k, T = sum (r_k x f_k + t_k) about the
    centre of mass, r_k = R(angle) d_k; the same semi-implicit Euler as a disc, v += (F/M + g) dt,
    omega += T/I dt, X += v dt, angle += omega dt; then every member's row from the clump:
    x_k = X + R(angle) d_k, v_k = v + omega x r_k, spin omega.  Members are summed in their order,
    so the result does not depend on the threads."""
    for c in range(cmem.shape[0]):
        if iaux[L.FLAG_GO] != 0:
            nm = cmem[c, 0]
            co = clump[c, L.CCOS]
            so = clump[c, L.CSIN]
            fx = 0.0
            fy = 0.0
            tq = 0.0
            for k in range(nm):
                i = cmem[c, 1 + k]
                dx = clump[c, L.CD + 2 * k]
                dy = clump[c, L.CD + 2 * k + 1]
                rx = co * dx - so * dy                # r_k = R(angle) d_k, world frame, m
                ry = so * dx + co * dy
                f_x = dst[i, L.SVX]
                f_y = dst[i, L.SVY]
                fx += f_x
                fy += f_y
                tq += rx * f_y - ry * f_x + dst[i, L.SW]   # (r_k x f_k)_z + member torque, N m
            m = clump[c, L.CM]
            inertia = clump[c, L.CI]
            vx = clump[c, L.CVX] + (fx / m + gx) * dt
            vy = clump[c, L.CVY] + (fy / m + gy) * dt
            w = clump[c, L.CW] + tq / inertia * dt
            if damp > 0.0:
                # background drag -gamma M v, torque -gamma I omega, implicit as for a disc
                f = 1.0 / (1.0 + damp * dt)
                if ti.static(energy):
                    eacc[cmem[c, 1]] += 0.5 * (m * (vx * vx + vy * vy) + inertia * w * w) * (1.0 - f * f)
                vx *= f
                vy *= f
                w *= f
            x = clump[c, L.CX] + vx * dt
            y = clump[c, L.CY] + vy * dt
            a = clump[c, L.CA] + w * dt
            cn = ti.cos(a)
            sn = ti.sin(a)
            clump[c, L.CX] = x
            clump[c, L.CY] = y
            clump[c, L.CA] = a
            clump[c, L.CVX] = vx
            clump[c, L.CVY] = vy
            clump[c, L.CW] = w
            clump[c, L.CCOS] = cn
            clump[c, L.CSIN] = sn
            for k in range(nm):
                i = cmem[c, 1 + k]
                dx = clump[c, L.CD + 2 * k]
                dy = clump[c, L.CD + 2 * k + 1]
                rx = cn * dx - sn * dy
                ry = sn * dx + cn * dy
                xk = x + rx
                yk = y + ry
                dst[i, L.SX] = xk
                dst[i, L.SY] = yk
                dst[i, L.SVX] = vx - w * ry             # v + omega x r, m/s
                dst[i, L.SVY] = vy + w * rx
                dst[i, L.SW] = w
                ddx = xk - props[i, L.PXR]
                ddy = yk - props[i, L.PYR]
                if not (ddx * ddx + ddy * ddy <= thr2):     # also true for NaN
                    ti.atomic_or(iaux[L.FLAG_BITS], L.REBUILD)

@ti.func
def _forget(hist: ti.template(), i, h, rolling: ti.template()):
    """A listed pair apart (and unbridged): its history slot h of disc i's row back to zero."""
    hist[i, h] = 0.0
    if ti.static(rolling):
        hist[i, h + 1] = 0.0

@ti.func
def _disc_pairs(src: ti.template(), nbr: ti.template(), hist: ti.template(), iaux: ti.template(),
                ring: ti.template(), i, xi_, yi, vxi, vyi, wi, ri, mi, i_beg, i_end, wr, r0, dt, ovl,
                k_n, c_n, k_t, c_t, mu, mu_r, coh, clip, crange, bond_n, bond_t, rolling: ti.template(),
                energy: ti.template(), cmode: ti.template()):
    """Disc i's contacts with the discs in its list: returns its force (fx, fy) [N], torque tq
    [N m], sum of |F_n| [N] and dissipated energy ed [J] from them, and hands the partner's share
    of a pair computed once to the block's ring (see :func:`_substep`).

    ``cmode`` picks a separately compiled variant (layout.COH_*; COH_PLAIN is the plain law's code):

    - COH_BRIDGES (crange > 0, ``LinearSpringDashpot.cohesion_range_m``): a pair that touched last
      substep or is bridged (history != 0, layout.BRIDGED) and is now apart by a gap s < crange
      pulls with coh exp(-BRIDGE_DECAY s / crange) along the line of centres and stays BRIDGED; a
      bridge forming (touching with history 0) releases its well's energy into ed.
    - COH_BONDS (``bond_strength_N`` > 0): a pair whose bond flag (the row's last history float) is
      set follows contact.bonded_law, touching or not, until its spring tension -k_n delta exceeds
      bond_n or its spring shear |k_t xi| exceeds bond_t; then the flag is cleared, the pair is an
      ordinary contact from its old spring on (or apart), and the springs' lost energy goes to ed."""
    hw = ti.static(L.hist_width(rolling, cmode == L.COH_BONDS))
    hb = ti.static(hw - 1)                            # the bond flag's offset in a slot (COH_BONDS)
    lam = crange / BRIDGE_DECAY                       # bridge decay length, m (divides only if > 0)
    well = coh * lam * (1.0 - ti.exp(-BRIDGE_DECAY))  # a bridge's energy at contact, J (bridge_energy_J)
    fx = 0.0
    fy = 0.0
    tq = 0.0
    fsum = 0.0
    ed = 0.0
    for k in range(nbr[i, 0]):
        j = nbr[i, 1 + k]
        # computed once (by the lower id): same block and ids less than RING apart
        once = j >= i_beg and j < i_end and ti.abs(j - i) < wr
        if j > i or not once:            # else the lower partner did this pair
            dx = src[j, L.SX] - xi_
            dy = src[j, L.SY] - yi
            rj = src[j, L.SR]
            rs = ri + rj
            d2 = dx * dx + dy * dy
            inside = d2 < rs * rs
            if ti.static(cmode == L.COH_BONDS):
                if hist[i, hw * k + hb] != 0.0:     # bonded: the bond acts across a gap too
                    inside = True
            if inside:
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
                xi_old = hist[i, hw * k]
                if ti.static(cmode == L.COH_BRIDGES):
                    h0 = xi_old
                    if h0 > 0.5 * L.BRIDGED:        # bridged across a gap until now: no spring yet
                        xi_old = 0.0
                    if ti.static(energy):
                        if h0 == 0.0 and j > i:     # a bridge forms: its well's energy is released, J
                            ed += well
                sq = ti.sqrt(mi * mj / (mi + mj))   # sqrt(m_eff), kg^0.5
                fn = 0.0
                ft = 0.0
                xin = 0.0
                mr = 0.0
                mrn = 0.0
                p = 0.0
                live = True
                if ti.static(cmode == L.COH_BONDS):
                    was = hist[i, hw * k + hb] != 0.0
                    held = False
                    if was:
                        fn, ft, xin, mr, mrn, p = bonded_law(
                            delta, vn, vt, wi - wj, xi_old, mr_old, sq, ri * rj / rs, dt, k_n, c_n,
                            k_t, c_t, mu_r, coh, rolling)
                        held = -k_n * delta <= bond_n and ti.abs(k_t * xin) <= bond_t
                        if not held:
                            hist[i, hw * k + hb] = 0.0     # the bond breaks, for good
                    if not held:
                        # an ordinary contact from the old spring on, if the discs still touch
                        fn, ft, xin, mr, mrn, p = linear_law(
                            delta, vn, vt, wi - wj, xi_old, mr_old, sq, ri * rj / rs, dt, k_n,
                            c_n, k_t, c_t, mu, mu_r, coh, clip, rolling)
                        live = d2 < rs * rs
                        if ti.static(energy):
                            if was and j > i:
                                # the springs' energy the break lets go, J: the tangential spring
                                # cut to the cap (all of it apart) and the normal one in tension
                                xk = xin if live else 0.0
                                dn = ti.min(delta, 0.0)
                                ed += 0.5 * k_t * (xi_old * xi_old - xk * xk) + 0.5 * k_n * dn * dn
                else:
                    fn, ft, xin, mr, mrn, p = linear_law(
                        delta, vn, vt, wi - wj, xi_old, mr_old, sq, ri * rj / rs, dt, k_n, c_n, k_t,
                        c_t, mu, mu_r, coh, clip, rolling)
                if ti.static(cmode == L.COH_BRIDGES):
                    if xin == 0.0:
                        xin = L.XI_TOUCH            # touching (layout: 0 means not touching)
                if live:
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
                        # on j: -F, and the torque r_j f_t - m_r (the contact point is -r_j n from
                        # j, the rolling couple is opposite), N and N m
                        q = r0 + (j & (wr - 1))
                        ring[q, 0] -= cfx
                        ring[q, 1] -= cfy
                        ring[q, 2] += rj * ft - mr
                        ring[q, 3] += afn
                else:
                    _forget(hist, i, hw * k, rolling)   # a bond broke apart: no contact left
            else:
                if ti.static(cmode == L.COH_BRIDGES):
                    bridged = False
                    if hist[i, hw * k] != 0.0:      # (Taichi's `and` does not short-circuit)
                        if d2 < (rs + crange) * (rs + crange):
                            bridged = True
                    if bridged:
                        # a bridge across the gap s = d - r_i - r_j: pull coh exp(-s / lambda) on i
                        # toward j (Richefeu et al. 2006), no tangential or rolling part, N
                        d = ti.sqrt(d2)
                        f = coh * ti.exp(-(d - rs) / lam)
                        cfx = f * dx / d
                        cfy = f * dy / d
                        fx += cfx
                        fy += cfy
                        fsum += f
                        hist[i, hw * k] = L.BRIDGED
                        if ti.static(rolling):
                            hist[i, hw * k + 1] = 0.0
                        if once:
                            q = r0 + (j & (wr - 1))
                            ring[q, 0] -= cfx
                            ring[q, 1] -= cfy
                            ring[q, 3] += f
                    else:
                        _forget(hist, i, hw * k, rolling)
                else:
                    _forget(hist, i, hw * k, rolling)
    return fx, fy, tq, fsum, ed

@ti.func
def _disc_walls(geo: ti.template(), nbr: ti.template(), wnbr: ti.template(), whist: ti.template(),
                iaux: ti.template(), eacc: ti.template(), tagacc: ti.template(), i, n, xi_, yi, vxi,
                vyi, wi, ri, mi, maxn, ob, os_, dt, ovl, k_n, c_n, k_t, c_t, mu, mu_r, coh, clip, mx, my, direct, fx, fy, tq, fsum, ed,
                rolling: ti.template(), energy: ti.template()):
    """Disc i's contacts with the segments in its wall-table row, added to (fx, fy, tq, fsum, ed)
    (returned); each contact's force on the segment and contact point go to the row's history, and
    with ``direct`` its force and moment about the domain centre (mx, my) to its tag's row of
    ``tagacc`` (atomics; else :func:`_sum_tags` does it, in a fixed order)."""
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
                k_n, c_n, k_t, c_t, mu, mu_r, coh, clip, rolling)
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
            if direct:                        # else _sum_tags adds them up after the pass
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
    return fx, fy, tq, fsum, ed

@ti.func
def _take_ring(ring: ti.template(), q, fx, fy, tq, fsum):
    """Add the lower partners' shares waiting in ring slot q to (fx, fy, tq, fsum) and zero the
    slot (for the disc RING ids on)."""
    fx += ring[q, 0]
    fy += ring[q, 1]
    tq += ring[q, 2]
    fsum += ring[q, 3]
    for c in ti.static(range(4)):
        ring[q, c] = 0.0
    return fx, fy, tq, fsum

@ti.func
def _sum_tags(wnbr: ti.template(), whist: ti.template(), iaux: ti.template(), tagacc: ti.template(),
              mx, my):
    """Serial: per segment tag, the force of the discs on it and its moment about the domain centre
    (mx, my) into ``tagacc`` [N, N m], from the forces and contact points the substep stored in the
    wall table (its first iaux[WALL_ROWS] rows), added in disc order (the table's rows) and slot
    order, as the discs would add them one after the other: the same sums every run,
    whatever thread ran which disc.  M = (c - X) x F_on_segment."""
    for a in range(iaux[L.WALL_ROWS]):
        for k in range(wnbr[a, 0]):
            hk = L.HS_W * k
            sfx = whist[a, hk + 2]                   # force on the segment, N (0: no contact)
            sfy = whist[a, hk + 3]
            if sfx != 0.0 or sfy != 0.0:
                tag = iaux[L.NFLAG + L.SEGI_W * wnbr[a, 1 + k] + 1]
                cfx = -sfx                           # force on the disc, N
                cfy = -sfy
                tagacc[tag, 0] += sfx
                tagacc[tag, 1] += sfy
                tagacc[tag, 2] += -(whist[a, hk + 4] - mx) * cfy + (whist[a, hk + 5] - my) * cfx

@ti.func
def _substep(src: ti.template(), dst: ti.template(), props: ti.template(), nbr: ti.template(),
             hist: ti.template(), wnbr: ti.template(), whist: ti.template(), geo: ti.template(),
             iaux: ti.template(), eacc: ti.template(), tagacc: ti.template(), ring: ti.template(),
             n, thr2, rolling: ti.template(), energy: ti.template(), clump: ti.template(),
             cmem: ti.template(), clumps: ti.template(), cmode: ti.template()):
    """One semi-implicit (symplectic) Euler step: forces at ``src`` state, v += a dt, x += v dt into
    ``dst`` (ping-pong buffers: every disc reads its partners' old state while the new is written).
    Per disc: :func:`_disc_pairs`, :func:`_disc_walls`, :func:`_take_ring`, :func:`_integrate`;
    then :func:`_sum_tags`.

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
    it and its moment about the domain centre (fx N, fy N, m N m).  With BLK > 1 (the CPU)
    :func:`_sum_tags` adds them up after the pass in disc order, the same every run whatever the
    threads did; with BLK = 1 each disc adds its own (atomics, in no fixed order).

    With ``clumps`` (a separately compiled variant: disc-only beds run the code above alone) a
    clump member is not integrated in the pair pass: its force waits in its new row and a second
    parallel loop, :func:`_integrate_clumps`, moves each clump and writes its members' rows."""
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
    crange = geo[L.CRANGE]
    bond_n = geo[L.BOND_N]
    bond_t = geo[L.BOND_T]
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
    nblk = (n + blk - 1) // blk
    direct = blk == 1                        # the discs add their segment forces to tagacc themselves
    # Taichi's CPU backend hands a range-for to its threads in chunks of up to 512 iterations, so a
    # loop over a few blocks would run on one thread: block bk is iteration 512 bk of the loop
    # (single-disc blocks, off the CPU: iteration bk)
    stride = L.BLOCK_STRIDE if blk > 1 else 1
    for t in range(stride * nblk):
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
                fx, fy, tq, fsum, ed = _disc_pairs(src, nbr, hist, iaux, ring, i, xi_, yi, vxi, vyi, wi,
                                                   ri, mi, i_beg, i_end, wr, r0, dt, ovl, k_n, c_n, k_t, c_t,
                                                   mu, mu_r, coh, clip, crange, bond_n, bond_t, rolling,
                                                   energy, cmode)
                fx, fy, tq, fsum, ed = _disc_walls(geo, nbr, wnbr, whist, iaux, eacc, tagacc, i, n, xi_,
                                                   yi, vxi, vyi, wi, ri, mi, maxn, ob, os_, dt, ovl, wk_n, wc_n,
                                                   wk_t, wc_t, wmu, wmu_r, wcoh, wclip, mx, my, direct, fx, fy, tq, fsum, ed, rolling,
                                                   energy)
                # the lower partners' shares (the slot is zero again for id i + RING), then step
                if wr > 1:                           # RING = 1 (BLK = 1): no ring
                    fx, fy, tq, fsum = _take_ring(ring, r0 + (i & (wr - 1)), fx, fy, tq, fsum)
                if ti.static(energy):
                    eacc[i] += ed
                if ti.static(clumps):
                    if props[i, L.PIM] > 0.0:
                        _integrate(src, dst, props, iaux, eacc, i, fx, fy, tq, fsum, dt, gx, gy, damp,
                                   thr2, energy)
                    else:
                        _park_member(dst, i, fx, fy, tq, fsum, ri, mi)
                else:
                    _integrate(src, dst, props, iaux, eacc, i, fx, fy, tq, fsum, dt, gx, gy, damp, thr2,
                               energy)
    if ti.static(clumps):
        _integrate_clumps(dst, props, iaux, eacc, clump, cmem, dt, gx, gy, damp, thr2, energy)
    if blk > 1 and iaux[L.FLAG_GO] != 0:
        _sum_tags(wnbr, whist, iaux, tagacc, mx, my)

@ti.kernel
def substep(src: nd, dst: nd, props: nd, nbr: nd, hist: nd, wnbr: nd, whist: nd, geo: nd,
            iaux: nd, eacc: nd, tagacc: nd, ring: nd, n: ti.i32, thr2: ti.f64, rolling: ti.template(),
            energy: ti.template(), cmode: ti.template(), pb: ti.i32, px: ti.f64, py: ti.f64, pc: ti.f64, ps: ti.f64,
            pvx: ti.f64, pvy: ti.f64, pw: ti.f64) -> ti.i32:
    """One substep (see :func:`_substep`) after placing body pb (pb < 0: none; the pose rides in the
    launch instead of a kernel of its own); returns flags | (substeps done << 16)."""
    iaux[L.FLAG_DONE] = 0
    _apply_pose(geo, pb, px, py, pc, ps, pvx, pvy, pw)
    _substep(src, dst, props, nbr, hist, wnbr, whist, geo, iaux, eacc, tagacc, ring, n, thr2,
             rolling, energy, geo, iaux, False, cmode)
    return iaux[L.FLAG_BITS] | (iaux[L.FLAG_DONE] << 16)

@ti.kernel
def substep4(a: nd, b: nd, props: nd, nbr: nd, hist: nd, wnbr: nd, whist: nd, geo: nd,
             iaux: nd, eacc: nd, tagacc: nd, ring: nd, n: ti.i32, thr2: ti.f64, rolling: ti.template(),
             energy: ti.template(), cmode: ti.template(), pb: ti.i32, px: ti.f64, py: ti.f64, pc: ti.f64, ps: ti.f64,
             pvx: ti.f64, pvy: ti.f64, pw: ti.f64) -> ti.i32:
    """Four substeps a->b->a->b->a in one launch (saves the Python and argument cost of three
    launches), after placing body pb as :func:`substep` does; stops early when one asks for a
    rebuild.  iaux[FLAG_DONE] counts those run."""
    iaux[L.FLAG_DONE] = 0
    _apply_pose(geo, pb, px, py, pc, ps, pvx, pvy, pw)
    for k in ti.static(range(4)):
        if ti.static(k % 2 == 0):
            _substep(a, b, props, nbr, hist, wnbr, whist, geo, iaux, eacc, tagacc, ring, n, thr2,
                     rolling, energy, geo, iaux, False, cmode)
        else:
            _substep(b, a, props, nbr, hist, wnbr, whist, geo, iaux, eacc, tagacc, ring, n, thr2,
                     rolling, energy, geo, iaux, False, cmode)
    return iaux[L.FLAG_BITS] | (iaux[L.FLAG_DONE] << 16)

@ti.kernel
def substep_clumps(src: nd, dst: nd, props: nd, nbr: nd, hist: nd, wnbr: nd, whist: nd, geo: nd,
                   iaux: nd, eacc: nd, tagacc: nd, ring: nd, clump: nd, cmem: nd, n: ti.i32,
                   thr2: ti.f64, rolling: ti.template(), energy: ti.template(), cmode: ti.template(), pb: ti.i32,
                   px: ti.f64, py: ti.f64, pc: ti.f64, ps: ti.f64, pvx: ti.f64, pvy: ti.f64,
                   pw: ti.f64) -> ti.i32:
    """:func:`substep` for a bed with clumps (rows ``clump``, members ``cmem``): the pair pass,
    then :func:`_integrate_clumps`."""
    iaux[L.FLAG_DONE] = 0
    _apply_pose(geo, pb, px, py, pc, ps, pvx, pvy, pw)
    _substep(src, dst, props, nbr, hist, wnbr, whist, geo, iaux, eacc, tagacc, ring, n, thr2,
             rolling, energy, clump, cmem, True, cmode)
    return iaux[L.FLAG_BITS] | (iaux[L.FLAG_DONE] << 16)

@ti.kernel
def substep4_clumps(a: nd, b: nd, props: nd, nbr: nd, hist: nd, wnbr: nd, whist: nd, geo: nd,
                    iaux: nd, eacc: nd, tagacc: nd, ring: nd, clump: nd, cmem: nd, n: ti.i32,
                    thr2: ti.f64, rolling: ti.template(), energy: ti.template(), cmode: ti.template(), pb: ti.i32,
                    px: ti.f64, py: ti.f64, pc: ti.f64, ps: ti.f64, pvx: ti.f64, pvy: ti.f64,
                    pw: ti.f64) -> ti.i32:
    """:func:`substep4` for a bed with clumps."""
    iaux[L.FLAG_DONE] = 0
    _apply_pose(geo, pb, px, py, pc, ps, pvx, pvy, pw)
    for k in ti.static(range(4)):
        if ti.static(k % 2 == 0):
            _substep(a, b, props, nbr, hist, wnbr, whist, geo, iaux, eacc, tagacc, ring, n, thr2,
                     rolling, energy, clump, cmem, True, cmode)
        else:
            _substep(b, a, props, nbr, hist, wnbr, whist, geo, iaux, eacc, tagacc, ring, n, thr2,
                     rolling, energy, clump, cmem, True, cmode)
    return iaux[L.FLAG_BITS] | (iaux[L.FLAG_DONE] << 16)

@ti.kernel
def set_pose(geo: nd, b: ti.i32, x: ti.f64, y: ti.f64, c: ti.f64, s: ti.f64, vx: ti.f64, vy: ti.f64,
             w: ti.f64):
    """Body b's pose on its own (see :func:`_apply_pose`), when it cannot ride in a substep launch."""
    _apply_pose(geo, b, x, y, c, s, vx, vy, w)


@ti.kernel
def set_geo(geo: nd, k: ti.i32, v: ti.f64):
    """geo[k] = v (one packed parameter)."""
    geo[k] = v

@ti.kernel
def zero_velocities(state: nd, n: ti.i32):
    """v = 0, omega = 0 for every disc (kinetic-energy quench while preparing a bed)."""
    for i in range(n):
        state[i, L.SVX] = 0.0
        state[i, L.SVY] = 0.0
        state[i, L.SW] = 0.0

@ti.kernel
def zero_clump_velocities(clump: nd):
    """v = 0, omega = 0 for every clump (its members' rows are stopped by zero_velocities)."""
    for c in range(clump.shape[0]):
        clump[c, L.CVX] = 0.0
        clump[c, L.CVY] = 0.0
        clump[c, L.CW] = 0.0

@ti.kernel
def touch(a: nd):
    """a[i] += 1 (ints) in parallel: a trivial parallel launch, by which the runtime finds the CPU
    thread pool's workers (taichi_dem.runtime)."""
    for i in range(a.shape[0]):
        a[i] += 1

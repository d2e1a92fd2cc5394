"""The contact law as a pointwise Taichi function (no field or array access).

Linear spring-dashpot after Cleary: normal F_n = k_n delta + gamma_n delta_dot with
gamma_n = 2 zeta sqrt(k_n m_eff) (Schwager & Poeschel 2008, Eq. 3); tangential Cundall-Strack spring
xi += v_t dt, F_t = -k_t xi - gamma_t v_t, capped at mu F_n with the spring truncated to the cap
(Cundall & Strack 1979); rolling resistance as an elastic-plastic spring with torque cap
mu_r R* F_n and stiffness k_r = k_t R*^2 (Ai, Chen, Rotter & Ooi 2011, model C without the
viscous part; k_r after Iwashita & Oda 1998); cohesion as a constant pull while overlapping.
:func:`bonded_law` is a bonded pair's (the contact bond of Potyondy & Cundall 2004): the same
springs and dashpots with tension allowed and no Coulomb cap; the kernel breaks the bond.

Sign conventions (2-D): n points from disc i to its partner, t = (-n_y, n_x).  delta > 0 overlap [m],
vn = approach speed d(delta)/dt [m/s], vt = sliding speed of i relative to the partner along t at
the contact [m/s], wrel = omega_i - omega_partner [rad/s].  Returned force on i is
-fn n + ft t [N]; torque on i is r_i ft + mr [N m].
"""
import taichi as ti


@ti.func
def linear_law(delta, vn, vt, wrel, xi_old, mr_old, sq, r_eff, dt,
               k_n, c_n, k_t, c_t, mu, mu_r, cohesion, clip, rolling: ti.template()):
    """Returns (fn, ft, xi_new, mr, mr_new, power_dissipated[W]).

    sq = sqrt(m_eff) [kg^0.5]; c_n = 2 zeta sqrt(k_n), c_t = 2 zeta sqrt(k_t) (precomputed)."""
    g_n = c_n * sq                                # N s/m
    fn_raw = k_n * delta + g_n * vn               # N, repulsive positive
    fn = fn_raw
    if clip != 0 and fn < 0.0:
        fn = 0.0
    fpos = ti.max(fn, 0.0)
    p = 0.0
    if fn_raw > 0.0 or clip == 0:
        p += g_n * vn * vn                         # dashpot power, W
    # tangential spring-dashpot with Coulomb cap
    g_t = c_t * sq
    xi = xi_old + vt * dt
    ft = -k_t * xi - g_t * vt
    cap = mu * fpos
    if ti.abs(ft) > cap:
        ft = cap if ft > 0.0 else -cap
        xi = -ft / k_t
        p += ti.abs(ft * vt)                        # sliding friction power
    else:
        p += g_t * vt * vt
    mr = 0.0
    mr_new = 0.0
    if ti.static(rolling):
        k_r = k_t * r_eff * r_eff                  # N m / rad
        mtrial = mr_old - k_r * wrel * dt
        mcap = mu_r * r_eff * fpos
        if ti.abs(mtrial) > mcap:
            mtrial = mcap if mtrial > 0.0 else -mcap
            p += ti.abs(mtrial * wrel)
        mr = mtrial
        mr_new = mtrial
    fn -= cohesion
    return fn, ft, xi, mr, mr_new, p


@ti.func
def bonded_law(delta, vn, vt, wrel, xi_old, mr_old, sq, r_eff, dt,
               k_n, c_n, k_t, c_t, mu_r, cohesion, rolling: ti.template()):
    """A bonded pair: returns (fn, ft, xi_new, mr, mr_new, power_dissipated[W]) as
    :func:`linear_law` does, with the normal spring-dashpot acting for delta of either sign (tension
    k_n delta < 0 held) and the tangential spring without a Coulomb cap (Potyondy & Cundall 2004,
    Int. J. Rock Mech. Min. Sci. 41, 1329, Sec. 2.2.1, contact bond).  The rolling couple keeps its
    cap mu_r R* max(F_n, 0), and the constant pull acts only while the discs overlap.  The caller
    breaks the bond when -k_n delta or |k_t xi_new| exceeds its strength."""
    g_n = c_n * sq                                # N s/m
    fn = k_n * delta + g_n * vn                   # N, tension negative
    p = g_n * vn * vn                             # dashpot power, W
    g_t = c_t * sq
    xi = xi_old + vt * dt                         # m
    ft = -k_t * xi - g_t * vt                     # N
    p += g_t * vt * vt
    mr = 0.0
    mr_new = 0.0
    if ti.static(rolling):
        k_r = k_t * r_eff * r_eff                  # N m / rad (Iwashita & Oda 1998)
        mtrial = mr_old - k_r * wrel * dt
        mcap = mu_r * r_eff * ti.max(fn, 0.0)
        if ti.abs(mtrial) > mcap:
            mtrial = mcap if mtrial > 0.0 else -mcap
            p += ti.abs(mtrial * wrel)
        mr = mtrial
        mr_new = mtrial
    if delta > 0.0:
        fn -= cohesion
    return fn, ft, xi, mr, mr_new, p

"""Case 2: DEM contact physics against closed forms.

* Two-disc head-on impact, linear spring-dashpot: with damping ratio zeta the overlap obeys
  m_eff x'' + 2 zeta sqrt(k_n m_eff) x' + k_n x = 0, so (unclipped force)
  e = exp(-pi zeta / sqrt(1 - zeta^2)) and t_c = pi / (omega_0 sqrt(1 - zeta^2)),
  omega_0 = sqrt(k_n / m_eff) [rad/s] (Schwager & Poeschel, PRE 77, 011304, 2008, Eqs. 7-8).
  With the force clipped at zero the contact ends at the earlier t* of their Sec. III, and the engine
  corrects zeta so that the configured e is still met; both variants are run.
* A disc rolling without slip down an incline: a = g sin(theta) / (1 + I/(m r^2)) = (2/3) g sin(theta)
  for I = m r^2 / 2 [m/s^2] (rigid-body dynamics, e.g. Goldstein, Classical Mechanics, rolling
  constraint).  A disc sliding (mu < tan(theta)/3): a = g (sin(theta) - mu cos(theta)) (Coulomb).
* A settled bed in a box: the walls carry the whole weight, sum F_y = sum m g (static equilibrium).
"""
from __future__ import annotations

import math

import numpy as np

from mechanism.model import GRAVITY_M_S2 as G   # g (m/s^2, along -y): the DEM-only cases use the mechanism's default

from coupling.studies.validation import plotting
from coupling.studies.validation.dem import Material, settle_after, td
from coupling.studies.validation.report import Measured
from coupling.studies.validation.runner import Context, case_group

RHO = 2650.0     # kg/m^3
R = 0.01         # m


def _impact(clip: bool, e: float = 0.5, k_n: float = 1.0e5, v0: float = 0.5, n_per_tc: int = 400):
    """Two equal discs approaching at +-v0/2; returns measured e, force-contact duration, formulas."""
    law = td().LinearSpringDashpot(k_n=k_n, restitution=e, friction=0.0, clip_normal=clip)
    m = RHO * math.pi * R * R * 1.0                     # kg (thickness 1 m)
    m_eff = 0.5 * m                                      # reduced mass of two equal discs [kg]
    zeta = law.damping_ratio
    w0 = math.sqrt(k_n / m_eff)                          # rad/s
    tc_formula = math.pi / (w0 * math.sqrt(1.0 - zeta * zeta))           # S&P 2008 Eq. 7 [s]
    e_formula = math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))  # S&P 2008 Eq. 8
    dt = tc_formula / n_per_tc
    sim = td().Simulation(law=law, gravity=(0.0, 0.0), thickness_m=1.0, dt=dt)
    gap = 0.2 * R
    x = np.array([[-R - gap, 0.0], [R + gap, 0.0]])
    sim.add_discs(x=x, radius=np.full(2, R), density=np.full(2, RHO),
                  v=np.array([[0.5 * v0, 0.0], [-0.5 * v0, 0.0]]))
    t, vrel, ovl = [], [], []
    n_steps = int((2.0 * gap / v0 + 3.0 * tc_formula) / dt)
    for _ in range(n_steps):
        sim.step(1)
        p = np.asarray(sim.positions())
        v = np.asarray(sim.velocities())
        t.append(sim.time)
        vrel.append(v[1, 0] - v[0, 0])
        ovl.append(2 * R - (p[1, 0] - p[0, 0]))
    t, vrel, ovl = map(np.asarray, (t, vrel, ovl))
    e_meas = vrel[-1] / v0                               # separation speed / approach speed
    # force acts while the relative velocity changes from one step to the next
    acting = np.abs(np.diff(vrel, prepend=-v0)) > 1e-9 * v0
    idx = np.flatnonzero(acting)
    tc_meas = (idx[-1] - idx[0] + 1) * dt
    tc_ref = law.contact_duration(m_eff) if clip else tc_formula
    return dict(e_meas=float(e_meas), e_formula=e_formula, tc_meas=float(tc_meas), tc_ref=tc_ref,
                tc_formula=tc_formula, zeta=zeta, dt=dt, t=t, vrel=vrel, ovl=ovl, k_n=k_n, e=e, v0=v0,
                m_eff=m_eff)


@case_group("contact", [
    ("contact.restitution_unclipped", "Two-disc restitution, force allowed to turn attractive"),
    ("contact.duration_unclipped", "Two-disc contact duration, force allowed to turn attractive"),
    ("contact.restitution_clipped", "Two-disc restitution, normal force clipped at zero (engine default)"),
    ("contact.duration_clipped", "Two-disc contact duration, normal force clipped at zero"),
])
def two_disc_impact(ctx: Context) -> dict[str, Measured]:
    out = {}
    fig, ax = plotting.new(1, 2, size=(10, 3.6))
    for clip in (False, True):
        r = _impact(clip)
        tag = "clipped" if clip else "unclipped"
        run = {"k_n_N_m": r["k_n"], "restitution_configured": r["e"], "zeta": r["zeta"],
               "m_eff_kg": r["m_eff"], "impact_speed_m_s": r["v0"], "dt_s": r["dt"],
               "clip_normal": clip}
        ax[0, 0].plot(r["t"] * 1e3, r["ovl"] * 1e3, label=tag)
        ax[0, 1].plot(r["t"] * 1e3, r["vrel"], label=tag)
        # unclipped: the formula of zeta is the reference; clipped: the configured e is the target
        out[f"contact.restitution_{tag}"] = Measured(
            r["e_meas"], run, reference_value=r["e_formula"] if not clip else r["e"],
            note=("exp(-pi zeta/sqrt(1-zeta^2)) with the engine's zeta" if not clip else
                          "zeta corrected by the engine so that the clipped contact returns e "
                          f"(exp(-pi zeta/sqrt(1-zeta^2)) would give {r['e_formula']:.4f})"))
        out[f"contact.duration_{tag}"] = Measured(
            r["tc_meas"], run, reference_value=r["tc_ref"],
            note=("t_c = pi/(omega0 sqrt(1-zeta^2))" if not clip else
                  f"clipped: force ends at t* < t_c = {r['tc_formula']:.4g} s (S&P 2008, Sec. III)")
            + f"; duration resolved to dt = {r['dt']:.3g} s")
    ax[0, 0].set_xlabel("t [ms]"); ax[0, 0].set_ylabel("overlap [mm]"); ax[0, 0].legend()
    ax[0, 1].set_xlabel("t [ms]"); ax[0, 1].set_ylabel("relative velocity [m/s]"); ax[0, 1].legend()
    ax[0, 0].set_title("Two-disc normal impact")
    path = plotting.save(fig, ctx.fig_dir / "contact_two_disc.png")
    for m in out.values():
        m.figures.append(path)
    return out


def _incline(theta_deg: float, mu: float, T: float = 0.4):
    """Disc released at rest on a static inclined segment; returns fitted acceleration along it."""
    th = math.radians(theta_deg)
    k_n = 1.0e6
    law = td().LinearSpringDashpot(k_n=k_n, restitution=0.5, friction=mu)
    sim = td().Simulation(law=law, gravity=(0.0, -G), thickness_m=1.0, dt=None)
    L = 2.0
    u = np.array([math.cos(th), -math.sin(th)])          # down-slope unit vector
    nrm = np.array([math.sin(th), math.cos(th)])         # outward normal of the slope
    sim.add_segment((0.0, 0.0), (float(L * u[0]), float(L * u[1])))
    m = RHO * math.pi * R * R
    delta_eq = m * G * math.cos(th) / k_n                # static overlap of the normal spring [m]
    x0 = 0.1 * u + (R - delta_eq) * nrm
    sim.add_discs(x=x0[None, :], radius=np.array([R]), density=np.array([RHO]))
    ts, ss, ws = [], [], []
    n = 40
    for _ in range(n):
        sim.advance(T / n)
        p = np.asarray(sim.positions())[0]
        ts.append(sim.time)
        ss.append(float((p - x0) @ u))
        ws.append(float(np.asarray(sim.spins())[0]))
    ts, ss = np.asarray(ts), np.asarray(ss)
    keep = ts > 0.1 * T                                  # skip the first contact transient
    c = np.polyfit(ts[keep], ss[keep], 2)
    return dict(a=2.0 * c[0], t=ts, s=ss, w=np.asarray(ws), dt=sim.dt, k_n=k_n)


@case_group("contact", [
    ("contact.incline_rolling", "Disc rolling without slip down a 20 deg incline: a = (2/3) g sin(theta)"),
    ("contact.incline_sliding", "Disc sliding down a 40 deg incline, mu = 0.1: a = g (sin - mu cos)"),
])
def incline(ctx: Context) -> dict[str, Measured]:
    out = {}
    fig, ax = plotting.new()
    for key, th, mu in (("contact.incline_rolling", 20.0, 0.5), ("contact.incline_sliding", 40.0, 0.1)):
        r = _incline(th, mu)
        thr = math.radians(th)
        rolls = mu >= math.tan(thr) / 3.0        # no-slip needs mu >= tan(theta)/3 for I = m r^2/2
        a_ref = (2.0 / 3.0) * G * math.sin(thr) if rolls else G * (math.sin(thr) - mu * math.cos(thr))
        out[key] = Measured(r["a"], {"theta_deg": th, "friction": mu, "k_n_N_m": r["k_n"],
                                     "radius_m": R, "dt_s": r["dt"], "fit": "s(t) quadratic, t > 0.04 s"},
                            reference_value=a_ref)
        ax[0, 0].plot(r["t"], r["s"], "o", ms=3, label=f"{th:.0f} deg, mu={mu} (DEM)")
        ax[0, 0].plot(r["t"], 0.5 * a_ref * r["t"] ** 2, "-", lw=1, label=f"{th:.0f} deg closed form")
    ax[0, 0].set_xlabel("t [s]"); ax[0, 0].set_ylabel("distance down the slope [m]"); ax[0, 0].legend(fontsize=8)
    ax[0, 0].set_title("Rolling and sliding on an incline")
    path = plotting.save(fig, ctx.fig_dir / "contact_incline.png")
    for m in out.values():
        m.figures.append(path)
    return out


def settled_box(ctx: Context, material: Material, width: float, height: float, r_mean: float,
                spread: float = 0.2, seed: int = 1):
    """A bed settled in an open box [0,width]x[0,..]; returns (sim, walls, info)."""
    sim = td().Simulation(law=material.law(), gravity=(0.0, -G), thickness_m=1.0, dt=None)
    H = height * 1.6
    walls = [sim.add_segment((0.0, 0.0), (width, 0.0)), sim.add_segment((0.0, 0.0), (0.0, H)),
             sim.add_segment((width, 0.0), (width, H))]
    pos, rad = td().fill_region(0.0, 0.0, width, height * 1.25, r_mean * (1.0 - spread),
                                radius_max=r_mean * (1.0 + spread), jitter=1.0, gap=0.02, seed=seed)
    sim.add_discs(x=pos, radius=rad, density=np.full(len(rad), material.density_kg_m3))
    info = settle_after(sim, ke_per_disc_J=1e-7, max_s=3.0, check_every_s=0.05, min_s=0.3)
    info.update(n_discs=len(rad), width_m=width, r_mean_m=r_mean, radius_spread=spread)
    return sim, walls, info


@case_group("contact", [
    ("contact.bed_wall_force", "Settled bed: total vertical wall force / total weight"),
])
def bed_weight(ctx: Context) -> dict[str, Measured]:
    mat = Material()
    width, height, r = (0.3, 0.25, 0.008) if ctx.quick else (0.6, 0.4, 0.006)
    sim, walls, info = settled_box(ctx, mat, width, height, r)
    W = float(np.sum(np.asarray(sim.masses())) * G)        # total weight [N] (per 1 m thickness)
    samples = []
    # the settled column still rings elastically (about +-1% of its weight); the time average of the
    # wall force over a window T equals the weight up to (change of momentum) / T
    for _ in range(200):
        sim.advance(0.0025)
        samples.append(-sum(float(np.asarray(w.force())[1]) for w in walls))
    fy = float(np.mean(samples))
    ctx.shared["settled_box"] = dict(pos=np.asarray(sim.positions()), rad=np.asarray(sim.radii()),
                                     width=width, material=mat, info=info)
    run = dict(info, **mat.as_run(), dt_s=sim.dt)
    return {"contact.bed_wall_force": Measured(fy / W, run, reference_value=1.0,
                                               note=f"time-averaged sum of wall forces {fy:.5g} N over 0.5 s (200 "
                                                    f"samples) vs weight {W:.5g} N (per metre thickness)")}

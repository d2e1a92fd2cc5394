"""Contact-law parameters and the pure formulas derived from them (damping, contact duration).

Symbols: k_n normal stiffness [N/m], e restitution [-], zeta damping ratio [-], m_eff reduced mass
[kg], omega_0 = sqrt(k_n / m_eff) [rad/s].  Forces are for the whole out-of-plane thickness of the
discs (see the package docstring), so k_n is in N/m for that thickness.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


def damping_ratio_unclipped(restitution: float) -> float:
    """zeta of a linear dashpot that gives restitution e when the normal force may turn attractive.

    Inverts e = exp(-pi zeta / sqrt(1 - zeta^2)) (Schwager & Poeschel, PRE 77, 011304, 2008, Eq. 8):
    zeta = -ln e / sqrt(pi^2 + ln^2 e).
    """
    e = float(restitution)
    if e >= 1.0:
        return 0.0
    le = math.log(e)
    return -le / math.sqrt(math.pi ** 2 + le ** 2)


def _clip_time(zeta: float) -> float:
    """omega_0 * t at which k x + gamma x' first returns to zero (clipped force ends the contact).

    For x(t) = (v0/omega_d) exp(-zeta omega_0 t) sin(omega_d t) the force k x + 2 zeta m omega_0 x'
    vanishes when cot(omega_d t) = (2 zeta^2 - 1) / (2 zeta sqrt(1 - zeta^2))
    (Schwager & Poeschel 2008, Sec. III).  Returned in units of 1/omega_0.
    """
    s = math.sqrt(1.0 - zeta * zeta)
    if zeta == 0.0:
        return math.pi / s
    # angle phi = omega_d t in (0, pi) with cot(phi) = (2 zeta^2 - 1) / (2 zeta s)
    phi = math.atan2(2.0 * zeta * s, 2.0 * zeta * zeta - 1.0)
    return phi / s


def restitution_clipped(zeta: float) -> float:
    """Restitution of a linear spring-dashpot whose normal force is clipped at zero.

    The discs separate (force zero) at omega_0 t* = _clip_time(zeta) with speed
    -x'(t*) = v0 exp(-zeta omega_0 t*) [zeta/s sin(phi) - cos(phi)], s = sqrt(1 - zeta^2),
    phi = s omega_0 t* (Schwager & Poeschel 2008, Eq. 23 in our notation); e = that / v0.
    """
    if zeta <= 0.0:
        return 1.0
    s = math.sqrt(1.0 - zeta * zeta)
    tau = _clip_time(zeta)
    phi = s * tau
    return math.exp(-zeta * tau) * (zeta / s * math.sin(phi) - math.cos(phi))


def damping_ratio_clipped(restitution: float) -> float:
    """zeta that gives restitution e with the normal force clipped at zero (bisection on
    :func:`restitution_clipped`, which decreases monotonically in zeta on (0, 0.95])."""
    e = float(restitution)
    if e >= 1.0:
        return 0.0
    lo, hi = 0.0, 0.95
    if restitution_clipped(hi) > e:
        raise ValueError(f"restitution={e} is below {restitution_clipped(hi):.3f}, the lowest a clipped "
                         "linear dashpot reaches with zeta <= 0.95; use clip_normal=False")
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if restitution_clipped(mid) > e:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def contact_duration(k_n: float, m_eff: float, zeta: float, clipped: bool = False) -> float:
    """Duration [s] of a binary collision of the linear spring-dashpot.

    Unclipped: t_c = pi / (omega_0 sqrt(1 - zeta^2)) (Schwager & Poeschel 2008, Eq. 7).
    Clipped: the force ends at t* of :func:`_clip_time`, earlier than t_c.
    """
    w0 = math.sqrt(k_n / m_eff)
    if clipped:
        return _clip_time(zeta) / w0
    return math.pi / (w0 * math.sqrt(1.0 - zeta * zeta))


# rupture distance / decay length of the capillary-style bridge (LinearSpringDashpot.cohesion_range_m):
# the pull at rupture is exp(-4) = 1.8 % of the contact pull, so the jump there is small
BRIDGE_DECAY = 4.0


def bridge_force_N(gap_m: float, cohesion_N: float, range_m: float) -> float:
    """Pull [N] of a bridge across a gap s [m] (0 <= s < range): F0 exp(-s / lambda), lambda = range /
    BRIDGE_DECAY (Richefeu et al. 2006, Phys. Rev. E 73, 051304); 0 at and beyond the range."""
    if range_m <= 0.0 or gap_m >= range_m:
        return 0.0
    lam = range_m / BRIDGE_DECAY
    return cohesion_N * math.exp(-max(gap_m, 0.0) / lam)


def bridge_energy_J(gap_m: float, cohesion_N: float, range_m: float) -> float:
    """Work [J] to pull a bridged pair from gap s [m] to rupture: int_s^range F ds =
    F0 lambda (exp(-s / lambda) - exp(-range / lambda)); at s = 0 it is the energy a bridge releases
    when it forms (the ledger counts it dissipated then), and the potential of a pair at gap s is
    minus this."""
    if range_m <= 0.0 or gap_m >= range_m:
        return 0.0
    lam = range_m / BRIDGE_DECAY
    return cohesion_N * lam * (math.exp(-max(gap_m, 0.0) / lam) - math.exp(-BRIDGE_DECAY))


@dataclass(frozen=True)
class LinearSpringDashpot:
    """Linear spring-dashpot contact after Cleary (normal spring + dashpot set from restitution,
    Cundall-Strack tangential spring with a Coulomb cap, optional rolling resistance and cohesion).

    k_n [N/m]; restitution e in (0, 1]; friction mu >= 0; k_t_ratio = k_t / k_n in (0, 1];
    rolling_friction mu_r >= 0 (dimensionless, rolling torque cap mu_r R* F_n); cohesion_N >= 0,
    a constant attraction [N] while discs overlap (the pull-off force); clip_normal: normal force
    never attractive (damping corrected so the measured restitution is still e).

    cohesion_range_m >= 0 [m]: 0 (the default) is the constant pull above, which ends when the discs
    part.  > 0 is a capillary-style bridge (disc-disc only): a pair that has touched keeps a pull
    F = cohesion_N exp(-s / lambda) across a gap s until s reaches the rupture distance
    cohesion_range_m, lambda = cohesion_range_m / BRIDGE_DECAY (the exponential bridge force of
    Richefeu, El Youssoufi & Radjai 2006, Phys. Rev. E 73, 051304, with the force cohesion_N in
    contact); a bridge forms only on contact, so parting and approaching differ (hysteresis).

    bond_strength_N >= 0 [N]: > 0 allows contact bonds (disc-disc only), made by
    ``Simulation.bond_contacts()`` between discs touching at that moment (the bank, not the spoil).
    A bonded pair is the contact-bond model of Potyondy & Cundall (2004, Int. J. Rock Mech. Min.
    Sci. 41, 1329, Sec. 2.2.1) without its moment: the normal spring k_n delta acts in tension too
    and the tangential spring has no Coulomb cap, until the spring tension -k_n delta exceeds
    bond_strength_N or the spring shear |k_t xi| exceeds bond_shear_strength_N (None: the same
    value); the bond then breaks for good and the pair is an ordinary contact (or apart).  The
    springs' stored energy at the break goes into the dissipated energy.  Exclusive of the bridges.
    """

    k_n: float
    restitution: float = 0.5
    friction: float = 0.5
    k_t_ratio: float = 2.0 / 7.0
    rolling_friction: float = 0.0
    cohesion_N: float = 0.0
    clip_normal: bool = True
    cohesion_range_m: float = 0.0
    bond_strength_N: float = 0.0
    bond_shear_strength_N: float | None = None

    def __post_init__(self):
        checks = [
            ("k_n", self.k_n, 0.0, math.inf, False),
            ("restitution", self.restitution, 0.0, 1.0, False),
            ("friction", self.friction, 0.0, math.inf, True),
            ("k_t_ratio", self.k_t_ratio, 0.0, 1.0, False),
            ("rolling_friction", self.rolling_friction, 0.0, math.inf, True),
            ("cohesion_N", self.cohesion_N, 0.0, math.inf, True),
            ("cohesion_range_m", self.cohesion_range_m, 0.0, math.inf, True),
            ("bond_strength_N", self.bond_strength_N, 0.0, math.inf, True),
        ]
        if self.bond_shear_strength_N is not None:
            checks.append(("bond_shear_strength_N", self.bond_shear_strength_N, 0.0, math.inf, False))
        for name, val, lo, hi, lo_closed in checks:
            try:
                v = float(val)
            except (TypeError, ValueError):
                raise ValueError(f"LinearSpringDashpot.{name} must be a number, got {val!r}") from None
            ok = math.isfinite(v) and (v >= lo if lo_closed else v > lo) and v <= hi
            if not ok:
                rng = f"{'[' if lo_closed else '('}{lo}, {hi}]"
                raise ValueError(f"LinearSpringDashpot.{name}={val!r} is outside the allowed range {rng}")
        if self.clip_normal:
            damping_ratio_clipped(self.restitution)  # raises for an unreachable restitution
        if self.bond_strength_N > 0.0 and self.cohesion_range_m > 0.0:
            raise ValueError("LinearSpringDashpot: bond_strength_N and cohesion_range_m are exclusive "
                             "(contact bonds or capillary-style bridges, not both)")
        if self.bond_shear_strength_N is not None and not self.bond_strength_N > 0.0:
            raise ValueError("LinearSpringDashpot.bond_shear_strength_N needs bond_strength_N > 0")

    @property
    def bonds(self) -> bool:
        """True when the law allows contact bonds (bond_strength_N > 0)."""
        return self.bond_strength_N > 0.0

    @property
    def bond_shear_N(self) -> float:
        """The bond's shear strength [N] (bond_shear_strength_N, or bond_strength_N when None)."""
        return self.bond_strength_N if self.bond_shear_strength_N is None else float(self.bond_shear_strength_N)

    @property
    def bond_break_gap_m(self) -> float:
        """Gap [m] at which a bonded pair pulled straight apart breaks: bond_strength_N / k_n."""
        return self.bond_strength_N / self.k_n

    @property
    def k_t(self) -> float:
        return self.k_n * self.k_t_ratio

    @property
    def damping_ratio(self) -> float:
        """zeta used in both normal and tangential dashpots."""
        if self.clip_normal:
            return damping_ratio_clipped(self.restitution)
        return damping_ratio_unclipped(self.restitution)

    def contact_duration(self, m_eff: float) -> float:
        """Normal collision duration [s] for reduced mass m_eff [kg]."""
        return contact_duration(self.k_n, m_eff, self.damping_ratio, self.clip_normal)

    def to_dict(self) -> dict:
        return dict(k_n=self.k_n, restitution=self.restitution, friction=self.friction,
                    k_t_ratio=self.k_t_ratio, rolling_friction=self.rolling_friction,
                    cohesion_N=self.cohesion_N, clip_normal=self.clip_normal,
                    cohesion_range_m=self.cohesion_range_m, bond_strength_N=self.bond_strength_N,
                    bond_shear_strength_N=self.bond_shear_strength_N)

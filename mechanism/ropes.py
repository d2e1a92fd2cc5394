"""Elastic, tension-only ropes: the pointwise laws of the physical front end (`mechanism.physical`).

A rope of axial stiffness EA (N) with an unstretched ("free") length L (m) between its drum and its
end, stretched by s = (geometric length) - L (m) at the rate s' (m/s), pulls with (Kelvin-Voigt
material, stress = E (strain + eta strain rate), times the metallic area; strain = s / L)

    T = max(0, EA / L * (s + eta * s'))        for s > 0
    T = 0                                      for s <= 0 (slack: a rope cannot push)

eta (s) is the rope's material loss time (config `damping_time_s`); the damping coefficient is
c = eta EA / L (N s/m).  The clip at zero stops damping from making a rope push while it unloads fast;
a slack rope (s <= 0) carries nothing whatever its rate.

Energy (J): elastic E = EA s^2 / (2 L) for s > 0, else 0.  Power the rope takes from its two ends,
T s' = dE/dt|_L + D, with the dissipation rate D = (T - EA s+ / L) s' >= 0 (= c s'^2 while taut and
unclipped, = -EA s s' / L > 0 when the clip acts).  When the drum reels the free length L at
dL/dt = -v, E also changes by dE/dL dL/dt = EA s^2 / (2 L^2) v (the span is re-rated as its free
length changes; `reeling_power`): the energy ledger of `mechanism.physical` carries that term.
"""
from __future__ import annotations

import math


def tension(EA, L_free, stretch, stretch_rate, eta):
    """Rope tension T (N), the law of the module docstring: EA (N), L_free (m), stretch (m),
    stretch_rate (m/s), eta = material loss time (s)."""
    if stretch <= 0.0:
        return 0.0
    t = EA / L_free * (stretch + eta * stretch_rate)
    return t if t > 0.0 else 0.0


def elastic_energy(EA, L_free, stretch):
    """Strain energy E = EA s^2 / (2 L) (J) of a taut rope, 0 when slack."""
    return 0.5 * EA * stretch * stretch / L_free if stretch > 0.0 else 0.0


def dissipation_rate(EA, L_free, stretch, stretch_rate, T):
    """D = (T - EA s+/L) s' (W), the part of the power T s' the rope does not store (>= 0)."""
    if stretch <= 0.0:
        return 0.0
    return (T - EA * stretch / L_free) * stretch_rate


def reeling_power(EA, L_free, stretch, haul_in_speed):
    """dE/dL * dL/dt = EA s+^2 / (2 L^2) * v (W) with dL/dt = -v (v = haul-in speed, m/s)."""
    if stretch <= 0.0:
        return 0.0
    return 0.5 * EA * stretch * stretch / (L_free * L_free) * haul_in_speed


def symplectic_euler_limit(omega, zeta):
    """Largest omega*dt at which semi-implicit (symplectic) Euler is stable on the damped oscillator
    x'' + 2 zeta omega x' + omega^2 x = 0 (damping force explicit in v).

    One step maps (v, x) by the matrix [[1 - 2 zeta W, -omega W], [W (1 - 2 zeta W)/omega, 1 - W^2]]
    (W = omega dt), with trace 2 - 2 zeta W - W^2 and determinant 1 - 2 zeta W.  Both eigenvalues lie
    inside the unit circle (Jury's criterion for a 2x2 map: |det| < 1 and |trace| < 1 + det) iff
    W < 2 (sqrt(1 + zeta^2) - zeta); for zeta = 0 this is the familiar W < 2 of leapfrog / symplectic
    Euler (Hairer, Lubich and Wanner, Geometric Numerical Integration, 2nd ed., sec. I.1 and I.5)."""
    return 2.0 * (math.sqrt(1.0 + zeta * zeta) - zeta)

"""The resolution rule of a cut (issue 18; docs/RESOLUTION.md): how deep, in mean disc diameters, the
teeth must cut before the cut's forces are the bed's and not the grains'.

Measured by ``python -m coupling.studies.resolution`` (a blade at fixed depth through beds whose
discs halve in radius, three beds per radius; docs/img/resolution_blade.json and
docs/img/resolution_blade_rule.json): :data:`BLADE_EXCESS` holds how far the steady blade force lay
above a resolved estimate, by two estimates: the Richardson limit of the first study's three radii
at each of its two depths, and the finest mean measured (r = 1.5 mm, 20 diameters) at 0.06 m over
both studies, and the finest at 0.09 m (30 diameters).  A cut of at least
:data:`RESOLVED_DEPTH_IN_DIAMETERS` lay 4-7 % above; one of 10 lay 13 % above.  Halving the radius
from 15 diameters (0.09 m deep) changed the force by 7 %, from 10 diameters by 13 %.
"""
from __future__ import annotations

import math

# the smallest measured depth at which the blade force lay within 10 % of its resolved estimate (+4-7 %
# at 15 diameters, +13 % at 10) and changed by under 10 % as the radius halved (7 % from 15, 13 % from 10:
# docs/RESOLUTION.md, section 5); the bench's own ladder agrees (its
# cutting resistance still falls 12 % from 12 to 25 diameters, section 3)
RESOLVED_DEPTH_IN_DIAMETERS = 15.0

# (cut depth / mean disc diameter [-], excess of the blade force over a resolved estimate [-]):
# docs/RESOLUTION.md, sections 1 and 5 (2026-12-17, 3 beds per radius); first the departures from
# the first study's Richardson limits (depths 0.03 and 0.06 m), then those from the finest mean at
# 0.06 m (225.8 N/m at 20 diameters) of both studies, then at 0.09 m from its finest (498.8 N/m at 30
# diameters; docs/img/resolution_blade_rule15.json)
BLADE_EXCESS = ((1.875, 0.623), (3.75, 0.194), (3.75, 0.382), (7.5, 0.060), (7.5, 0.144), (15.0, 0.054),
                (3.75, 0.358), (5.0, 0.265), (7.5, 0.124), (10.0, 0.129), (15.0, 0.036),
                (15.0, 0.070))


def error_band(depth_in_diameters: float) -> tuple[float, float] | None:
    """The measured band (lowest, highest) of the excess force at this depth in diameters [-]:
    linear in log(depth) between the measured depths, both ends held beyond them (so beyond 15
    diameters it is the finest measured, an upper bound), None for a depth <= 0."""
    if not depth_in_diameters > 0.0:
        return None
    depths = sorted({x for x, _ in BLADE_EXCESS})
    lo = [min(e for x, e in BLADE_EXCESS if x == d) for d in depths]
    hi = [max(e for x, e in BLADE_EXCESS if x == d) for d in depths]
    z = math.log(depth_in_diameters)
    zs = [math.log(d) for d in depths]
    if z <= zs[0]:
        return lo[0], hi[0]
    if z >= zs[-1]:
        return lo[-1], hi[-1]
    k = max(i for i in range(len(zs) - 1) if zs[i] <= z)
    w = (z - zs[k]) / (zs[k + 1] - zs[k])
    return lo[k] + w * (lo[k + 1] - lo[k]), hi[k] + w * (hi[k + 1] - hi[k])


def resolution_warning(max_cut_depth_m: float | None, depth_in_diameters: float | None) -> str | None:
    """The warning of a run whose cut is shallower than the rule (None when it meets it): names the
    key to change, ``bed.disc_radius_m``, and the measured band of :func:`error_band`."""
    if depth_in_diameters is None or not 0.0 < depth_in_diameters < RESOLVED_DEPTH_IN_DIAMETERS:
        return None
    lo, hi = error_band(depth_in_diameters)
    return (f"bed.disc_radius_m: the teeth cut {max_cut_depth_m:.2f} m deep, {depth_in_diameters:.1f} disc "
            f"diameters (< {RESOLVED_DEPTH_IN_DIAMETERS:g}): a cut this shallow against the grain size is "
            f"dominated by grain-scale interlocking, so its forces and fill depend on the disc radius; a blade "
            f"this deep in diameters measured {100 * lo:+.0f} to {100 * hi:+.0f} % above its resolved force "
            f"(docs/RESOLUTION.md)")

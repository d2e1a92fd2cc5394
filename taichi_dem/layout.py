"""Memory layout, decided in one place: indices into the packed parameter/geometry array ``geo``,
the packed int array ``iaux`` (flags, then per-segment ints), and the per-disc rows.

Packing keeps the number of kernel arguments small (each ndarray argument costs ~5 us per launch).
"""
# --- geo (float, 1-D): parameters, then bodies (5 floats each), then segments (8 floats each)
K_N, ZETA, K_T, MU, MU_R, COH, CLIP, CN, CT = 0, 1, 2, 3, 4, 5, 6, 7, 8   # disc-disc law
# CN = 2 zeta sqrt(k_n), CT = 2 zeta sqrt(k_t): the dashpot is CN sqrt(m_eff) [N s/m]
WALL = 9                                                      # disc-segment law: same slots at +9
GX, GY, DT, SKIN, OVL = 18, 19, 20, 21, 22
XMIN, YMIN, XMAX, YMAX, CELL, NCX, NCY = 23, 24, 25, 26, 27, 28, 29
MAXN, MAXS, NSEG, NBODY, OB, OS, CELLCAP, DAMP = 30, 31, 32, 33, 34, 35, 36, 37
BLK = 38        # discs per block of the substep's pair pass (kernels._substep); 1 off the CPU
RING = 39       # accumulator slots per block (a power of 2, kernels._substep)
CRANGE = 40     # disc-disc bridge rupture distance [m] (LinearSpringDashpot.cohesion_range_m; 0: none)
BOND_N, BOND_T = 41, 42   # contact bonds' tensile and shear strength [N] (0: no bonds)
NPARAM = 43
BLOCK_STRIDE = 512   # a block is every 512th iteration of its range-for (Taichi's CPU chunk size)
RING_MAX = 4096      # most ring slots per block: pairs of ids further apart are computed twice
BODY_W = 11     # per body: x, y, vx, vy, omega (world), first and end segment, bounding box
BX, BY, BVX, BVY, BW, BS0, BS1, BXMIN, BYMIN, BXMAX, BYMAX = range(11)   # the box (world, m) is
# rewritten by every list rebuild, so only rebuilds read it
SEG_W = 8       # ax, ay, bx, by (world), then the same in the body frame

# --- iaux (int, 1-D): flags then segments (4 ints each: body, tag, owns_end_a, owns_end_b)
FLAG_BITS, FLAG_DISC, FLAG_OTHER, FLAG_CELL, FLAG_GO, FLAG_DONE, FLAG_NEED = 0, 1, 2, 3, 4, 5, 6
WALL_ROWS = 7   # rows in use of the current wall table (= wlist[0]), for the substep's tag sums
NFLAG = 8
SEGI_W = 4

REBUILD = 1
OVERLAP = 2
NONFINITE = 4
OUTSIDE = 8
CELL_OVERFLOW = 16
NBR_OVERFLOW = 32
SEG_OVERFLOW = 64
WALL_OVERFLOW = 128     # the wall-contact table is too small: not an error, the host grows it and rebuilds
ERRORS = OVERLAP | NONFINITE | OUTSIDE | CELL_OVERFLOW | NBR_OVERFLOW | SEG_OVERFLOW
FLAG_MASK = 0xFF        # rebuild returns flags | (discs near segments << 8)

# --- state rows (float, N x 8 = one 64-byte cache line in f64): x, y, vx, vy, omega, radius, mass,
# sum of normal contact force magnitudes.  Radius and mass ride along so that a partner's data is one line.
SX, SY, SVX, SVY, SW, SR, SM, SF = 0, 1, 2, 3, 4, 5, 6, 7
STATE_W = 8
# --- props rows (float, N x 4): 1/m, 1/I, x and y at the last rebuild; 1/m = 1/I = 0 marks a clump
# member (its clump is integrated instead, kernels._integrate_clumps)
PIM, PII, PXR, PYR = 0, 1, 2, 3
PROPS_W = 4
# --- clump rows (float, M x CLUMP_W): COM x, y [m], angle [rad], vx, vy [m/s], omega [rad/s],
# mass [kg], moment of inertia about the COM [kg m^2], cos and sin of the angle, then up to
# MAX_MEMBERS member offsets (dx, dy) in the clump frame [m]; clump members (int, M x (1 + MAX_MEMBERS)):
# [count, disc ids...].  A member's state row carries the clump mass in SM (the contact law's m_eff)
# and, between the pair pass and the clump pass of a substep, its force and torque in the new
# buffer's SVX, SVY, SW (kernels._substep).
CX, CY, CA, CVX, CVY, CW, CM, CI, CCOS, CSIN, CD = range(11)
MAX_MEMBERS = 4
CLUMP_W = CD + 2 * MAX_MEMBERS
# --- neighbour rows (int, N x (MAXN + 2)): [n_nbr, j_1..j_MAXN, wall slot (-1: no segment near)]
# --- history rows (float, N x HW*MAXN): per neighbour [xi] (tangential spring, m), or [xi, mr]
# (and rolling moment, N m) when the law has rolling resistance, then with contact bonds a last
# float, 1.0 for an intact bond and 0.0 for none: hist_width(rolling, bonds) floats.
# The reduced mass is recomputed from the partner's state row, so it is not stored.
# --- wall table, one row per disc near a segment (W rows, grown by the host as needed):
# wnbr (int, W x (MAXS + 1)) [n_seg, s_1..s_MAXS]; whist (float, W x HS_W*MAXS) per segment slot
# [xi, mr, fx, fy, cx, cy] (spring, rolling moment, force on the segment N, contact point m).
# Keeping these out of the per-disc rows keeps the rows of the many discs far from any wall short.
HS_W = 6
NBR_CAP = 64    # most neighbour slots a disc may have (the in-place rebuild copies its row locally)
NBR_AUTO_START = 8   # neighbour slots a new simulation starts with unless max_neighbours is given:
# the rows grow when a rebuild finds a disc with more partners (a settled 2-D bed has 6 or fewer),
# since the substep streams whole rows and row width costs time as well as memory


# A pair's first history float (the tangential spring xi) also carries the capillary-style bridge
# (cohesion_range_m > 0): out of contact, BRIDGED marks a pair whose bridge holds and 0 one without;
# in contact with bridges on, a spring of exactly 0 is stored as XI_TOUCH, so that 0 always means
# "not touching last substep" (XI_TOUCH m of spring is k_t 1e-30 N of force: none)
BRIDGED = 1.0e30
XI_TOUCH = 1.0e-30


def hist_width(rolling: bool, bonds: bool = False) -> int:
    """Floats per neighbour in a history row (the bond flag, if any, is the last)."""
    return 1 + int(bool(rolling)) + int(bool(bonds))


# the substep's cohesion variants (a template argument of the pair pass, kernels._disc_pairs)
COH_PLAIN, COH_BRIDGES, COH_BONDS = 0, 1, 2


def cohesion_mode(law) -> int:
    """The pair pass's variant for a law: bridges, bonds or neither."""
    if law.cohesion_range_m > 0.0:
        return COH_BRIDGES
    if law.bond_strength_N > 0.0:
        return COH_BONDS
    return COH_PLAIN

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
MAXN, MAXS, NSEG, NBODY, OB, OS = 30, 31, 32, 33, 34, 35
NPARAM = 40
BODY_W = 5      # x, y, vx, vy, omega (world)
SEG_W = 8       # ax, ay, bx, by (world), then the same in the body frame

# --- iaux (int, 1-D): flags then segments (4 ints each: body, tag, owns_end_a, owns_end_b)
FLAG_BITS, FLAG_DISC, FLAG_OTHER, FLAG_CELL, FLAG_GO, FLAG_DONE = 0, 1, 2, 3, 4, 5
NFLAG = 8
SEGI_W = 4

REBUILD = 1
OVERLAP = 2
NONFINITE = 4
OUTSIDE = 8
CELL_OVERFLOW = 16
NBR_OVERFLOW = 32
SEG_OVERFLOW = 64
ERRORS = OVERLAP | NONFINITE | OUTSIDE | CELL_OVERFLOW | NBR_OVERFLOW | SEG_OVERFLOW

# --- state rows (float, N x 8 = one 64-byte cache line in f64): x, y, vx, vy, omega, radius, mass,
# sum of normal contact force magnitudes.  Radius and mass ride along so that a partner's data is one line.
SX, SY, SVX, SVY, SW, SR, SM, SF = 0, 1, 2, 3, 4, 5, 6, 7
STATE_W = 8
# --- props rows (float, N x 6): radius, 1/m, 1/I, m, x and y at the last rebuild
PR, PIM, PII, PM, PXR, PYR = 0, 1, 2, 3, 4, 5
PROPS_W = 6
# --- neighbour rows (int): [n_nbr, j_1..j_MAXN, n_seg, s_1..s_MAXS]
# --- history rows (float): [xi, mr, sqrt(m_eff)] per neighbour, then [xi, mr, fx, fy, cx, cy] per
# segment slot (sqrt(m_eff) is set at the rebuild, so the substep needs no division for it)
HN_W = 3
HS_W = 6

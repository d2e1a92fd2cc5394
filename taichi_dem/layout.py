"""Memory layout, decided in one place: indices into the packed parameter/geometry array ``geo``,
the packed int array ``iaux`` (flags, then per-segment ints), and the per-disc rows.

Packing keeps the number of kernel arguments small (each ndarray argument costs ~5 us per launch).
"""
# --- geo (float, 1-D): parameters, then bodies (5 floats each), then segments (8 floats each)
K_N, ZETA, K_T, MU, MU_R, COH, CLIP = 0, 1, 2, 3, 4, 5, 6   # disc-disc law
WALL = 7                                                      # disc-segment law: same 7 slots at +7
GX, GY, DT, SKIN, OVL = 14, 15, 16, 17, 18
XMIN, YMIN, XMAX, YMAX, CELL, NCX, NCY = 19, 20, 21, 22, 23, 24, 25
MAXN, MAXS, NSEG, NBODY, OB, OS = 26, 27, 28, 29, 30, 31
NPARAM = 32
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

# --- state rows (float, N x 6): x, y, vx, vy, omega, sum of contact force magnitudes
SX, SY, SVX, SVY, SW, SF = 0, 1, 2, 3, 4, 5
STATE_W = 6
# --- props rows (float, N x 6): radius, 1/m, 1/I, m, x and y at the last rebuild
PR, PIM, PII, PM, PXR, PYR = 0, 1, 2, 3, 4, 5
PROPS_W = 6
# --- neighbour rows (int): [n_nbr, j_1..j_MAXN, n_seg, s_1..s_MAXS]
# --- history rows (float): [xi, mr] per neighbour, then [xi, mr, fx, fy, cx, cy] per segment slot
HN_W = 2
HS_W = 6

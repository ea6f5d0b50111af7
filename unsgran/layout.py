"""Column layout of the flat arrays the kernels share. Defined once, used everywhere.

State ``q`` (n_cell, 4), conserved, in each cell's own frame:
    H   bed-normal thickness h [m]
    HU  h*u1, momentum along t1 [m^2/s]
    HV  h*u2, momentum along t2 [m^2/s]
    HP  h*p, the transported pore variable (h*p_b [Pa m] or h*lambda [m]; 0 when dry)

Primitive/derived cell values ``prim`` (n_cell, 8), recomputed after every step:
    H, U1, U2 [m/s], P (the specific pore variable), KG [m/s^2] the pressure coefficient
    ((1-lambda) k + lambda) g_n, so that the wave speed is sqrt(KG h), TAU_S [m^2/s^2]
    the static friction capacity per unit area (yield stress / density), LAM the pore
    pressure ratio lambda = p_b / (rho g_n h) and DIV the velocity divergence [1/s]
    that chose the earth-pressure coefficient (docs/physics.md, "Earth-pressure
    coefficient k").

Physics coefficients ``phys`` (float64 array, 0 switches a term off):
    PH_DRAG  3 v_f mu / rho [m^2/s]: basal pore-fluid drag  -PH_DRAG u / h
    PH_VISC  v_f mu / rho [m^2/s]: viscous diffusion  PH_VISC h lap(u)
    PH_INT   sin(phi_int) (0: off): cross-slope internal friction of eqs. (3)-(4)
    PH_SOURCE  weight of the explicit cell source h (g_t - g_n grad b): 1 for the
             fractional-step scheme, 0 for wave propagation (which folds it into the edges)

Static cell geometry ``cgeo`` (n_cell, 13): see the C_* names.
Static edge geometry ``egeo`` (n_edge, 6): see the E_* names.
"""

H, HU, HV, HP = 0, 1, 2, 3
N_STATE = 4

P_H, P_U1, P_U2, P_P, P_KG, P_TAUS, P_LAM, P_DIV = 0, 1, 2, 3, 4, 5, 6, 7
N_PRIM = 8

PH_DRAG, PH_VISC, PH_INT, PH_SOURCE = 0, 1, 2, 3
N_PHYS = 4

(
    C_AREA,  # true 3-D area [m^2]
    C_INRAD,  # inradius [m]
    C_GN,  # normal gravity g_n = -g.n [m/s^2]
    C_GT1,  # tangential gravity components [m/s^2]
    C_GT2,
    C_PHI,  # gravitational potential g z of the centroid [m^2/s^2]
    C_B,  # bed offset along the normal (bump) at the centroid [m]
    C_DB1,  # gradient of the bed offset in the cell frame [-]
    C_DB2,
    C_K11,  # curvature tensor [1/m]
    C_K12,
    C_K22,
    C_AOP,  # area / perimeter [m]
) = range(13)
N_CGEO = 13

(
    E_LEN,  # edge length [m]
    E_NL1,  # in-plane normal (left -> right) in the left cell's frame
    E_NL2,
    E_NR1,  # the same normal in the right cell's frame
    E_NR2,
    E_DIST,  # distance between the two centroids along the normal [m]
    E_PHI,  # g z of the edge midpoint [m^2/s^2] (second order)
    E_B,  # bed offset at the edge midpoint [m] (second order)
) = range(8)
N_EGEO = 8

# Reconstruction geometry ``rgeo`` (n_cell, 3, 5) at order 2, per local edge k of a cell
# (at order 1 with wave propagation only its first column, (n_cell, 3, 1): what the
# hydrostatic fraction reads):
#   R_PHI_NBR   potential Phi = g z + g_n b [m^2/s^2] of the neighbour across edge k
#   R_C1, R_C2  least-squares weights: grad f = sum_k (R_C1, R_C2)_k (f_k - f_c), f_k the
#               value across local edge k (the cell's own value across a boundary edge)
#   R_D1, R_D2  offset of the edge midpoint from the centroid, in the cell frame [m]
# (the potential of the edge midpoint, g z_e + g_n b_e with the cell's own g_n, comes from
# egeo's E_PHI, E_B and cgeo's C_GN: the reconstruction reads those rows anyway)
R_PHI_NBR, R_C1, R_C2, R_D1, R_D2 = 0, 1, 2, 3, 4
N_RGEO = 5
# Reconstructed edge-midpoint states ``recon`` (n_edge, 2, 4) of the second-order scheme,
# written by the prepare pass for side 0 (the edge's left cell) and 1 (its right cell),
# in the edge frame (normal left -> right):
#   RE_H   thickness h_e [m] (negative: not admissible, the edge stays first order)
#   RE_UN, RE_UT  normal and tangential velocity [m/s], RE_P the pore variable
RE_H, RE_UN, RE_UT, RE_P = 0, 1, 2, 3
N_RECON = 4

# Per-edge results of the edge pass ``eflux`` (n_edge, 9; 11 where the rest test runs):
(
    F_MASS,  # volume flux left -> right times edge length [m^3/s]
    F_PORE,  # flux of h*p left -> right times edge length
    F_ML1,  # momentum fluctuation into the left cell (its frame) times length [m^3/s^2]
    F_ML2,
    F_MR1,  # momentum fluctuation into the right cell (its frame) times length
    F_MR2,
    F_DIV,  # mean normal velocity at the edge times length [m^2/s] (div u, grad u)
    F_UT,  # mean tangential velocity at the edge times length [m^2/s] (grad u)
    F_SIG,  # mean g_n h (1 - lambda) at the edge times length [m^3/s^2] (its gradient)
    # where the rest test runs (wave propagation, a material with static friction) only:
    F_DL,  # the Riemann solver's own normal fluctuations between the two edge states, into
    F_DR,  # the left and the right side (edge frame), times length: how it divides the
    # jump of the interface pressure, which the rest test divides anew
) = range(11)
N_EFLUX = 9  # the columns of every run
N_EFLUX_REST = 11  # with the rest test's two

# The state outside each inflow edge ``inflow_state`` (n_inflow_edge, 5), in the order of
# the inflow edges, set from the hydrographs at the time of every stage (with the normal
# gravity g_n of the edge's cell):
#   IN_H   thickness [m] (0: the edge is a wall at this time)
#   IN_UN  velocity along the edge's outward normal [m/s] (-speed: into the domain)
#   IN_P   the specific pore variable (p_b [Pa] or lambda, as P_P)
#   IN_KG  pressure coefficient ((1 - lambda) k + lambda) g_n [m/s^2], k that of no deformation
#   IN_SIG driving stress g_n h (1 - lambda) [m^2/s^2] (as F_SIG's, per unit length)
#   IN_WAVE the fastest wave speed |u| + sqrt(kg h) of the hydrograph's rows [m/s] while it
#          runs (0 before its first and after its last time): the edge's rate is at least
#          that, so that a step never outruns what is about to enter
IN_H, IN_UN, IN_P, IN_KG, IN_SIG, IN_WAVE = 0, 1, 2, 3, 4, 5
N_INFLOW = 6

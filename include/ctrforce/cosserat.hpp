// ctrforce — exact Cosserat-rod model of an externally loaded CTR (Rucker, Jones & Webster,
// IEEE T-RO 26(5) 2010), integrated with SUNDIALS (ARKODE explicit RK or CVODE Adams) and
// solved by shooting.
//
// Formulation. The reference frame R(s) is a Bishop (rotation-minimising) frame of the shared
// backbone: R' = R [u_B]x with u_B = [u_x, u_y, 0]. Tube i's material frame is R Rz(theta_i),
// so its torsion is u_iz = theta_i'. With K_i = diag(E_i I_i, E_i I_i, G_i J_i),
// u*_i = [0, kappa_i, 0] (docs/design.md §1) and the internal force n(s) known in closed form from the
// loads (no shape dependence, the loads are in the world frame), the equations are
//   p'       = R e3
//   R'       = R [u_B]x,   u_B,xy = (R^T m + sum_i E_i I_i Rz(theta_i) u*_i)_xy / sum_i E_i I_i
//   m'       = -p' x n(s)                                   (Rucker 2010 eq. 5, no moments)
//   theta_i' = u_iz
//   u_iz'    = (E_i I_i / G_i J_i) kappa_i u_ix,  u_ix = (Rz(theta_i)^T u_B)_x   (eq. 12)
// with p(0) = 0, R(0) = I, theta_i(0) = alpha_i + (L_i - beta_i) u_iz(0) (paper eq. 7: the
// transmission behind the base only twists), (R^T m)_z(0) = sum_i G_i J_i u_iz(0), and the
// boundary conditions u_iz(beta_i) = 0 (free tube ends) and m(beta_1) = 0 (no tip moment).
// Shooting unknowns: (R^T m)_xy(0) and u_iz(0), i = 1..n.
#pragma once

// The concept is split along its parts:
//   cosserat/types.hpp       options and result
//   cosserat/nvector.hpp     SUNDIALS serial vectors as Eigen maps, fused kernels
//   cosserat/rod.hpp         state layout and right-hand side
//   cosserat/integrator.hpp  SUNDIALS ARKODE / CVODE integrators
//   cosserat/shooting.hpp    CosseratModel (immutable), CosseratWorkspace (per thread), one shot
//   cosserat/unloaded.hpp    the unloaded problem's residual on its equilibria's manifold (m = 0)
//   cosserat/samples.hpp     the recorded backbone read back (positions, force, energy, result)
//   cosserat/stability_pass.hpp   the conjugate-point stability test
//   cosserat/stability_reuse.hpp  carrying a stability verdict along a warm path
//   cosserat/solver.hpp      Newton + continuation (solver kit), the CosseratSolver facade
#include "ctrforce/cosserat/solver.hpp"

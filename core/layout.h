/* layout.h - stage 3 (paper section 2.5): edge lengths from the radii and
 * the triangles laid out in the plane (internal). Directions are
 * propagated as angles (sums of corner angles), not recomputed from placed
 * points, so round-off does not grow ring by ring. */
#ifndef CM_LAYOUT_H
#define CM_LAYOUT_H
#include "tri.h"

/* uv[2*nv]: out; vertices in no face are left untouched. *residual: the
 * largest relative mismatch |  |p_i - p_j| - l_ij | / l_ij over all edges,
 * with l_ij = 2 r_k sin phi_k from the face where it was laid out.
 * Face angles: phi of halfedge h in face k is cm_edge_phi(rho_k - rho_l,
 * theta_h) for interior edges, pi - theta_h on the boundary. */
cm_status cm_layout(const cm_tri *t, const double *theta, const double *rho,
                    double *uv, double *residual, cm_error *err);
#endif

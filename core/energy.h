/* energy.h - stage 2's pure functions (internal): the Clausen function,
 * Im Li2(e^{x+i theta}), the edge functions of paper Eq. 6 and the
 * Bobenko-Springborn energy (Eq. 8), its gradient (Eq. 9) and Hessian
 * (Eq. 10) in log-radius variables rho (one per face).
 * Sign: dF/dx = f(-x) for F(x) = Im Li2(e^{x+i theta}) (see
 * shared/data/reference/README.md), which gives Eq. 9 exactly. */
#ifndef CM_ENERGY_H
#define CM_ENERGY_H
#include "tri.h"

double cm_clausen(double x);                    /* Cl2(x), abs error <= 1e-15 */
double cm_imli2_exp(double x, double theta);    /* Im Li2(exp(x + i theta)), theta in (0,pi) */
/* f(x) = atan2(sin th, e^x - cos th), with e^x - cos th = expm1(x) + 2 sin^2(th/2). */
double cm_edge_phi(double x, double theta);
/* sin th / (cosh x - cos th), with cosh x - cos th = 2 sinh^2(x/2) + 2 sin^2(th/2). */
double cm_edge_weight(double x, double theta);

/* theta[h] per halfedge (equal on twins), rho[nf]. */
double cm_energy_value(const cm_tri *t, const double *theta, const double *rho);
void cm_energy_gradient(const cm_tri *t, const double *theta, const double *rho,
                        double *grad /* nf */);
#endif

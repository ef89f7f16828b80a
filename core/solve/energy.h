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

/* Per-edge constants, for evaluating one edge many times (Newton's loop):
 * computed once by cm_edge_consts_init, they save the trigonometry of
 * theta and one Clausen value per evaluation. */
typedef struct cm_edge_consts {
    double theta, eps;     /* theta, and pi - theta to full precision */
    double sin_theta, h2;  /* sin theta, 2 sin^2(theta/2) */
    double cl2_2theta;     /* Cl2(2 theta) */
} cm_edge_consts;
void cm_edge_consts_init(cm_edge_consts *c, double theta);
/* F(x) + F(-x) = 2 F(-|x|) + |x| (pi - theta): the part of an interior
 * edge's term in Eq. 8 that depends on x = rho_k - rho_l. */
double cm_edge_energy(double x, const cm_edge_consts *c);
/* f(x), f(-x) = pi - theta - f(x) (absolute accuracy ~1e-16) and w(x). */
void cm_edge_eval(double x, const cm_edge_consts *c, double *phi, double *phi_neg, double *w);

/* theta[h] per halfedge (equal on twins), rho[nf]. */
double cm_energy_value(const cm_tri *t, const double *theta, const double *rho);
void cm_energy_gradient(const cm_tri *t, const double *theta, const double *rho,
                        double *grad /* nf */);
#endif

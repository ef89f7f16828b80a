/* test_energy_derivatives.c - identities and derivatives of core/solve/energy.c
 * that need no reference data: symmetries and the duplication formula of
 * Cl2, f(x) + f(-x) = pi - theta, dF/dx = f(-x) and df/dx = -w/2 (the sign
 * the paper's text gets wrong, see energy.h), and on a small random
 * triangulation the gradient (Eq. 9) against central differences of the
 * energy (Eq. 8) and the Hessian (Eq. 10) against central differences of
 * the gradient. Finite-difference tolerances are stated where used:
 * step h gives truncation ~h^2 |S'''| and round-off ~eps |S| / h.
 */
#include "energy.h"
#include "testlib.h"
#include <stdint.h>
#include <float.h>
#include <string.h>

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static double urand(void) /* uniform in [0, 1), splitmix64 */
{
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return (double)(z >> 11) * 0x1.0p-53;
}
static double urange(double a, double b) { return a + (b - a) * urand(); }

static void test_clausen_identities(void)
{
    /* Catalan's constant G = Cl2(pi/2) (a mathematical constant, not an
     * output of this code). */
    CHECK_NEAR(cm_clausen(M_PI_2), 0.91596559417721901505, 2e-16);
    CHECK_EQ_INT(cm_clausen(0.0) == 0.0, 1);
    CHECK_NEAR(cm_clausen(M_PI), 0.0, 1e-16);
    double worst = 0;
    for (int i = 0; i < 2000; i++) {
        double x = urange(-7.0, 7.0);
        double c = cm_clausen(x);
        double slope = fabs(log(fabs(2.0 * sin(0.5 * x))));
        /* odd: exact up to rounding of the two evaluations */
        CHECK_NEAR(cm_clausen(-x), -c, 4e-16);
        /* 2 pi-periodic: x + 2 pi is rounded by up to ulp(x + 2 pi) ~ 1.8e-15,
         * which Cl2 turns into slope * 1.8e-15 */
        CHECK_NEAR(cm_clausen(x + 2.0 * M_PI), c, 1e-15 + slope * 2e-15);
        CHECK_NEAR(cm_clausen(x - 4.0 * M_PI), c, 1e-15 + slope * 4e-15);
        /* duplication Cl2(2x) = 2 Cl2(x) - 2 Cl2(pi - x): ties together the
         * two series of energy.c across their switch points
        * (pi - x is rounded by up to ulp(pi - x), amplified by the slope
         * of Cl2 at pi - x, |log|2 cos(x/2)||) */
        double d = cm_clausen(2.0 * x) - 2.0 * c + 2.0 * cm_clausen(M_PI - x);
        double slope_pi = fabs(log(fabs(2.0 * cos(0.5 * x))));
        CHECK_NEAR(d, 0.0, 3e-15 + 2.0 * slope_pi * fabs(M_PI - x) * DBL_EPSILON);
        if (fabs(d) > worst) worst = fabs(d);
    }
    printf("Cl2 duplication formula: max residual %.3g\n", worst);
    /* small arguments: Cl2(t) = t - t log t + t^3/72 + O(t^5), relative */
    double t = 1e-8;
    CHECK_NEAR(cm_clausen(t) / (t - t * log(t) + t * t * t / 72.0), 1.0, 1e-15);
}

static void test_edge_functions(void)
{
    const double thetas[] = {1e-9, 1e-6, 1e-3, 0.2, 1.0, 2.0, 3.0, M_PI - 1e-6};
    for (size_t i = 0; i < sizeof thetas / sizeof *thetas; i++) {
        double th = thetas[i];
        /* f(0) = (pi - theta)/2, relative even for tiny theta and for theta
         * near pi (where pi - theta needs pi beyond M_PI: + PI_LO) */
        double eps = (M_PI - th) + 1.2246467991473532e-16;
        CHECK_NEAR(cm_edge_phi(0.0, th) / (0.5 * eps), 1.0, 1e-15);
        /* w(0) = sin th / (1 - cos th) = cot(th/2), relative */
        CHECK_NEAR(cm_edge_weight(0.0, th) * tan(0.5 * th), 1.0, 1e-14);
        for (int j = 0; j < 50; j++) {
            double x = urange(-4.0, 4.0);
            CHECK_NEAR(cm_edge_phi(x, th) + cm_edge_phi(-x, th), M_PI - th, 1e-15);
            /* the cancellation-free forms agree with Eq. 6 / Eq. 10 as printed
             * where those are well conditioned */
            if (th > 0.1) {
                CHECK_NEAR(cm_edge_phi(x, th), atan2(sin(th), exp(x) - cos(th)), 1e-14);
                double w = sin(th) / (cosh(x) - cos(th));
                CHECK_NEAR(cm_edge_weight(x, th) / w, 1.0, 1e-13);
            }
        }
    }
    /* dF/dx = f(-x) and df/dx = -w/2, by 4th-order central differences,
     * h = 1e-3: truncation h^4 |F^(5)| / 30 <~ 1e-12 / theta^4 for |x| not
     * inside the kink of width theta; round-off eps |F| / h ~ 1e-12. */
    double worst_F = 0, worst_f = 0;
    for (int j = 0; j < 400; j++) {
        double th = j % 10 == 0 ? 1e-6 : urange(0.05, M_PI - 0.05);
        double x = urange(-3.0, 3.0);
        if (th < 1e-3 && fabs(x) < 0.3) x = copysign(0.3 + fabs(x), x);
        double h = 1e-3;
        double dF = (8.0 * (cm_imli2_exp(x + h, th) - cm_imli2_exp(x - h, th))
                     - (cm_imli2_exp(x + 2 * h, th) - cm_imli2_exp(x - 2 * h, th))) / (12.0 * h);
        double df = (8.0 * (cm_edge_phi(x + h, th) - cm_edge_phi(x - h, th))
                     - (cm_edge_phi(x + 2 * h, th) - cm_edge_phi(x - 2 * h, th))) / (12.0 * h);
        double scale = 1.0 + 1.0 / (th * th * th * th);
        if (th < 1e-3) scale = 1.0; /* |x| >= 0.3 >> theta: smooth there */
        CHECK_NEAR(dF, cm_edge_phi(-x, th), 1e-10 * scale);
        CHECK_NEAR(df, -0.5 * cm_edge_weight(x, th), 1e-9 * scale);
        /* the wrong sign of the paper's text would give f(x) here */
        if (fabs(dF - cm_edge_phi(-x, th)) > worst_F) worst_F = fabs(dF - cm_edge_phi(-x, th));
        if (fabs(df + 0.5 * cm_edge_weight(x, th)) > worst_f)
            worst_f = fabs(df + 0.5 * cm_edge_weight(x, th));
    }
    printf("dF/dx - f(-x): max %.3g; df/dx + w/2: max %.3g\n", worst_F, worst_f);
    /* F at x -> -inf is r sin th to first order; at x -> +inf, x (pi - th) */
    CHECK_NEAR(cm_imli2_exp(-40.0, 1.0) / (exp(-40.0) * sin(1.0)), 1.0, 1e-15);
    CHECK_NEAR(cm_imli2_exp(40.0, 1.0) / (40.0 * (M_PI - 1.0)), 1.0, 1e-15);
    /* F(x) - F(-x) = x (pi - th) (the inversion formula), at moderate x */
    for (int j = 0; j < 100; j++) {
        double th = urange(0.01, 3.1), x = urange(-2, 2);
        CHECK_NEAR(cm_imli2_exp(x, th) - cm_imli2_exp(-x, th), x * (M_PI - th), 4e-15);
    }
    /* the precomputed-constant forms Newton uses agree with the plain ones,
     * also where e^x over- or underflows */
    const double xs[] = {-800, -40, -3, -0.5, -1e-7, 0, 1e-7, 0.5, 3, 40, 800};
    for (size_t i = 0; i < sizeof thetas / sizeof *thetas; i++) {
        cm_edge_consts c;
        cm_edge_consts_init(&c, thetas[i]);
        CHECK_NEAR(c.cl2_2theta, cm_clausen(2.0 * thetas[i]), 1e-15);
        for (size_t j = 0; j < sizeof xs / sizeof *xs; j++) {
            double x = xs[j], th = thetas[i], p, pn, w;
            cm_edge_eval(x, &c, &p, &pn, &w);
            CHECK_NEAR(p, cm_edge_phi(x, th), 1e-15);
            CHECK_NEAR(pn, cm_edge_phi(-x, th), 4e-16 * M_PI);
            CHECK_NEAR(w, cm_edge_weight(x, th), 1e-14 * cm_edge_weight(x, th));
            double e = cm_edge_energy(x, &c), ref = cm_imli2_exp(x, th) + cm_imli2_exp(-x, th);
            CHECK_NEAR(e, ref, 1e-15 * fmax(1.0, fabs(ref)));
            CHECK(isfinite(e) && isfinite(p) && isfinite(w));
        }
    }
    /* F(0, th) = Cl2(th) */
    for (int j = 0; j < 100; j++) {
        double th = urange(0.0, M_PI);
        CHECK_NEAR(cm_imli2_exp(0.0, th), cm_clausen(th), 1e-15);
    }
}

/* An (n+1) x (n+1) grid of vertices (positions are not needed), each square split along a
 * random diagonal: a disk with 2 n^2 faces, boundary and interior edges. */
static cm_tri *grid_tri(int n)
{
    cm_error err;
    int nv = (n + 1) * (n + 1);
    cm_tri *t = cm_tri_create(nv, 2 * n * n, nv, 2 * n * n);
    if (!t) return NULL;
    int32_t *T = t->tri;
    for (int j = 0; j < n; j++) {
        for (int i = 0; i < n; i++) {
            int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
            int f = 2 * (j * n + i);
            if (urand() < 0.5) {
                int32_t q[6] = {a, b, d, a, d, c};
                memcpy(T + 3 * f, q, sizeof q);
            } else {
                int32_t q[6] = {a, b, c, b, d, c};
                memcpy(T + 3 * f, q, sizeof q);
            }
        }
    }
    for (int h = 0; h < 3 * t->nf; h++) t->len[h] = 1.0;
    if (cm_tri_build_twins(t, &err) != CM_OK) {
        cm_tri_free(t);
        return NULL;
    }
    return t;
}

static void test_energy_derivatives(void)
{
    cm_tri *t = grid_tri(4); /* 32 faces */
    CHECK(t != NULL);
    if (!t) return;
    int nf = t->nf, nh = 3 * nf;
    double *theta = malloc(nh * sizeof *theta), *rho = malloc(nf * sizeof *rho);
    double *g = malloc(nf * sizeof *g), *gp = malloc(nf * sizeof *gp), *gm = malloc(nf * sizeof *gm);
    double *H = calloc((size_t)nf * nf, sizeof *H), *r2 = malloc(nf * sizeof *r2);
    CHECK(theta && rho && g && gp && gm && H && r2);
    if (!(theta && rho && g && gp && gm && H && r2)) goto done;
    int ninterior = 0, nboundary = 0;
    for (int h = 0; h < nh; h++) {
        int tw = t->twin[h];
        if (tw < 0) { theta[h] = urange(0.2, 2.5); nboundary++; }
        else if (h < tw) { theta[h] = theta[tw] = urange(0.2, 2.5); ninterior++; }
    }
    CHECK(ninterior > 0 && nboundary > 0);
    for (int f = 0; f < nf; f++) rho[f] = urange(-1.0, 1.0);

    /* Gradient vs central differences of S, h = 1e-5: truncation
     * h^2 |S'''| / 6 ~ 1e-11, round-off ~ 1e-15 * 100 / 2e-5 ~ 1e-8 worst. */
    cm_energy_gradient(t, theta, rho, g);
    double worst_g = 0;
    for (int f = 0; f < nf; f++) {
        double h = 1e-5, keep = rho[f];
        rho[f] = keep + h;
        double sp = cm_energy_value(t, theta, rho);
        rho[f] = keep - h;
        double sm = cm_energy_value(t, theta, rho);
        rho[f] = keep;
        double fd = (sp - sm) / (2 * h);
        CHECK_NEAR(g[f], fd, 2e-8);
        if (fabs(g[f] - fd) > worst_g) worst_g = fabs(g[f] - fd);
    }
    /* Eq. 9 directly: 2 pi - sum 2 f(rho_k - rho_l) - sum_bdy 2 (pi - theta) */
    for (int f = 0; f < nf; f++) {
        double s = 2 * M_PI;
        for (int i = 0; i < 3; i++) {
            int h = 3 * f + i, tw = t->twin[h];
            s -= tw < 0 ? 2 * (M_PI - theta[h])
                        : 2 * atan2(sin(theta[h]), exp(rho[f] - rho[tw / 3]) - cos(theta[h]));
        }
        CHECK_NEAR(g[f], s, 1e-13);
    }
    /* Scale direction: S(rho + c) - S(rho) = c sum_k dS/drho_k, and the
     * gradient sum does not depend on rho. */
    double gsum = 0;
    for (int f = 0; f < nf; f++) gsum += g[f];
    double s0 = cm_energy_value(t, theta, rho);
    for (int f = 0; f < nf; f++) r2[f] = rho[f] + 0.75;
    CHECK_NEAR(cm_energy_value(t, theta, r2) - s0, 0.75 * gsum, 1e-12);
    cm_energy_gradient(t, theta, r2, gp);
    for (int f = 0; f < nf; f++) CHECK_NEAR(gp[f], g[f], 1e-14);

    /* Hessian of Eq. 10: w_e (e_k - e_l)(e_k - e_l)^T per interior edge,
     * against central differences of the gradient, h = 1e-6 (truncation
     * ~1e-12, round-off ~1e-15 / 1e-6 = 1e-9). */
    for (int h = 0; h < nh; h++) {
        int tw = t->twin[h];
        if (tw < 0 || h > tw) continue;
        int k = h / 3, l = tw / 3;
        double w = cm_edge_weight(rho[k] - rho[l], theta[h]);
        H[(size_t)k * nf + k] += w;
        H[(size_t)l * nf + l] += w;
        H[(size_t)k * nf + l] -= w;
        H[(size_t)l * nf + k] -= w;
    }
    double worst_h = 0;
    for (int j = 0; j < nf; j++) {
        double h = 1e-6, keep = rho[j];
        rho[j] = keep + h;
        cm_energy_gradient(t, theta, rho, gp);
        rho[j] = keep - h;
        cm_energy_gradient(t, theta, rho, gm);
        rho[j] = keep;
        for (int i = 0; i < nf; i++) {
            double fd = (gp[i] - gm[i]) / (2 * h);
            CHECK_NEAR(H[(size_t)i * nf + j], fd, 1e-8);
            if (fabs(H[(size_t)i * nf + j] - fd) > worst_h) worst_h = fabs(H[(size_t)i * nf + j] - fd);
        }
    }
    printf("random grid (%d faces, %d interior, %d boundary edges): gradient vs FD %.3g, "
           "Hessian vs FD %.3g\n", nf, ninterior, nboundary, worst_g, worst_h);
done:
    free(theta); free(rho); free(g); free(gp); free(gm); free(H); free(r2);
    cm_tri_free(t);
}

int main(void)
{
    test_clausen_identities();
    test_edge_functions();
    test_energy_derivatives();
    return cm_test_finish("test_energy_derivatives");
}

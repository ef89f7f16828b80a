/* energy.c - the circle-pattern energy of paper section 2.1: the Clausen
 * function, F(x) = Im Li2(e^{x + i theta}) (Eq. 8), the edge angle
 * f(x) of Eq. 6, the Hessian weight of Eq. 10, and the energy S (Eq. 8)
 * with its gradient (Eq. 9) over a cm_tri.
 *
 * Sign convention (shared/data/reference/README.md): dF/dx = f(-x). Then
 * for an interior edge between faces k, l with x = rho_k - rho_l,
 *   d/drho_k [F(x) + F(-x) - (pi - theta)(rho_k + rho_l)] = -2 f(x),
 * using f(x) + f(-x) = pi - theta, which is Eq. 9; d/dx of -2 f(x) is
 * sin theta / (cosh x - cos theta), the weight of Eq. 10 (whose text writes
 * cosh(d rho_k - d rho_l): a typo for cosh(rho_k - rho_l)).
 *
 * Accuracy, measured against 40-digit values (the shared tables in
 * tests/unit/test_energy.c, and ~7000 mpmath points during development):
 * cm_clausen within 4.2e-16 absolute for its double argument (the table's
 * 9e-15 at x = 2 pi is the rounding of 2 pi to a double, times the slope
 * log|2 sin(x/2)|); cm_imli2_exp within 8.3e-16 max(1, |x|) absolute, and
 * within 6e-15 relative where F is tiny because x -> -inf (power series)
 * or theta -> pi (every Clausen argument is an offset from the nearest
 * multiple of pi/2 formed without cancellation, pi - theta with pi split
 * in two doubles). The one weak spot is theta < 1e-8 with |x| < 1e-7:
 * there Cl2(2 omega) - Cl2(2 omega + 2 theta) cancels and the relative
 * error reaches 5e-8 (absolute 1e-18), harmless for the energy.
 */
#include "energy.h"
#include <math.h>

/* pi = PI_HI + PI_LO and pi/2 likewise (PI_HI = M_PI); PI_HI - t is
 * exact for t in [pi/2, 2 pi] (Sterbenz), so (PI_HI - t) + PI_LO is pi - t
 * to a relative 1e-16 even when t is within 1e-10 of pi. */
#define PI_HI 3.141592653589793116
#define PI_LO 1.2246467991473532e-16
#define PIO2_HI 1.5707963267948966192
#define PIO2_LO 6.123233995736766e-17
#define LOG2 0.69314718055994530942

/* Series coefficients, derived as follows. Cl2'(t) = -log|2 sin(t/2)| and
 *   log(sin u / u) = -sum_{n>=1} 2^{2n-1} |B_2n| u^{2n} / (n (2n)!),
 * so integrating termwise,
 *   Cl2(t) = t - t log|t| + sum_{n>=1} c_n t^{2n+1},  c_n = |B_2n| / (2n (2n+1)!),
 * converging for |t| < 2 pi (term ratio (t / 2 pi)^2). By the duplication
 * formula Cl2(2t) = 2 Cl2(t) - 2 Cl2(pi - t),
 *   Cl2(pi - t) = t log 2 - sum_{n>=1} (4^n - 1) c_n t^{2n+1},
 * converging for |t| < pi (ratio (t / pi)^2). We use the first for
 * |t| <= 2 pi/3 and the second for |pi - t| <= pi/3, where both ratios are
 * at most 1/9: 17 terms leave a truncation error below 2e-19. The c_n were
 * computed from exact rational Bernoulli numbers and rounded once. */
#define CL2_TERMS 17
static const double cl2_c0[CL2_TERMS] = {
    0.013888888888888888,    6.944444444444444e-05,   7.873519778281683e-07,
    1.1482216343327455e-08,  1.8978869988971e-10,     3.387301370953521e-12,
    6.372636443183181e-14,   1.2462059912950672e-15,  2.5105444608999545e-17,
    5.178258806090623e-19,   1.0887357368300849e-20,  2.325744114302087e-22,
    5.03519521314739e-24,    1.1026499294381215e-25,  2.4386585509007344e-27,
    5.440142678856253e-29,   1.2228340131217352e-30};
static const double cl2_cpi[CL2_TERMS] = {
    0.041666666666666664,    0.0010416666666666667,   4.96031746031746e-05,
    2.927965167548501e-06,   1.941538399871733e-07,   1.3870999114054669e-08,
    1.0440290284867003e-09,  8.167010963952224e-11,   6.5812165661369675e-12,
    5.429792727596475e-13,   4.5664875671936356e-14,  3.901950904063069e-15,
    3.3790622573736396e-16,  2.9599033551444004e-17,  2.618489678118693e-18,
    2.336523488582129e-19,   2.1008128377954317e-20};

static double horner(const double *c, double u)
{
    double p = c[CL2_TERMS - 1];
    for (int n = CL2_TERMS - 2; n >= 0; n--) p = p * u + c[n];
    return p;
}

/* Cl2(t) for |t| <= 2 pi/3 (odd in t; relative accuracy near 0). */
static double cl2_near0(double t)
{
    if (t == 0.0) return 0.0;
    double u = t * t;
    return t - t * log(fabs(t)) + t * u * horner(cl2_c0, u);
}

/* Cl2(pi - t) for |t| <= pi/3 (odd in t; relative accuracy near t = 0). */
static double cl2_nearpi(double t)
{
    double u = t * t;
    return t * LOG2 - t * u * horner(cl2_cpi, u);
}

double cm_clausen(double x)
{
    if (!isfinite(x)) return NAN;
    /* t = x - m pi, |t| <= pi/2, with pi in two parts: each fma rounds once,
     * so t is accurate relative to itself (for |m| < 2^40). That matters
     * at multiples of pi: near 2k pi the slope -log|2 sin(x/2)| is large,
     * and near odd multiples Cl2 is small and should stay relatively
     * accurate. Cl2 is 2 pi-periodic, so only the parity of m counts. */
    double m = nearbyint(x / PI_HI);
    double t = fma(-m, PI_HI, x);
    t = fma(-m, PI_LO, t);
    if (fmod(m, 2.0) == 0.0) return cl2_near0(t);            /* x = 2k pi + t */
    if (fabs(t) <= M_PI / 3.0) return cl2_nearpi(-t);         /* x = pi + t */
    /* pi/3 < |t| <= pi/2: the offset from the even multiple on t's side is
     * between pi/2 and 2 pi/3, inside the series' range. */
    double u = t > 0 ? (t - PI_HI) - PI_LO : (t + PI_HI) + PI_LO;
    return cl2_near0(u);
}

/* F(x, theta) for x <= 0, |e^x| <= 1/e: the power series
 * sum_k r^k sin(k theta) / k^2 with z^k = (r e^{i theta})^k by complex
 * multiplication (both products in Im(z^k z) have the same sign when theta
 * is near 0 or near pi, so small values keep their relative accuracy).
 * Since |Im z^k| <= k r^k sin(theta) and F >= 0.7 r sin(theta) for r <= 1/e,
 * the tail after term K is below 2.3 r^K/(K+1) relative: stop at 4e-18. */
static double imli2_series(double r, double c, double s)
{
    double zr = r * c, zi = r * s, pr = zr, pi_ = zi, rk = r, sum = zi;
    for (int k = 2; k <= 64; k++) {
        double nr = pr * zr - pi_ * zi, ni = pr * zi + pi_ * zr;
        pr = nr;
        pi_ = ni;
        rk *= r;
        sum += pi_ / ((double)k * (double)k);
        if (rk <= 4e-18 * (double)(k + 1)) break;
    }
    return sum;
}

static double cl2_of_2theta(double theta, double eps)
{
    if (theta <= M_PI / 3.0) return cl2_near0(2.0 * theta);
    if (theta >= 2.0 * M_PI / 3.0) return -cl2_near0(2.0 * eps);
    return cl2_nearpi(2.0 * ((PIO2_HI - theta) + PIO2_LO));
}

void cm_edge_consts_init(cm_edge_consts *c, double theta)
{
    double h = sin(0.5 * theta);
    c->theta = theta;
    c->eps = (PI_HI - theta) + PI_LO; /* pi - theta, see PI_HI */
    c->sin_theta = sin(theta);
    c->h2 = 2.0 * h * h;
    c->cl2_2theta = cl2_of_2theta(theta, c->eps);
}

/* F(x, theta) for x <= 0 and theta in [0, pi]. */
static double imli2_nonpositive(double x, const cm_edge_consts *c)
{
    double theta = c->theta, eps = c->eps, st = c->sin_theta;
    if (x <= -1.0) {
        double cs = theta <= M_PI_2 ? cos(theta) : -cos(eps);
        return imli2_series(exp(x), cs, st);
    }
    /* Kummer's relation (Lewin, Polylogarithms and Associated Functions,
     * ch. 5), r = e^x:
     *   F = omega x + (Cl2(2 omega) + Cl2(2 theta) - Cl2(2 omega + 2 theta)) / 2,
     *   omega = -arg(1 - r e^{i theta}) = atan2(r sin th, 1 - r cos th),
     * which is f(-x) (so dF/dx = f(-x) is visible here). For x <= 0,
     * 1 - r cos th = -expm1(x) + 2 r sin^2(th/2) > 0, so omega in [0, pi/2],
     * and beta = pi/2 - omega = atan2(1 - r cos th, r sin th) exactly. */
    /* r = e^x from expm1 (x >= -1 here, so 1 + em keeps r's relative
     * accuracy); one atan2: the smaller of omega and beta comes from it
     * (relative accuracy where it is tiny), the other, >= pi/4, as pi/2
     * minus it with pi/2 in two parts (no cancellation). */
    double em = expm1(x), r = 1.0 + em;
    double a = -em + r * c->h2, b = r * st, omega, beta;
    if (b <= a) {
        omega = atan2(b, a);
        beta = (PIO2_HI - omega) + PIO2_LO;
    } else {
        beta = atan2(a, b);
        omega = (PIO2_HI - beta) + PIO2_LO;
    }
    double A = omega <= M_PI / 3.0 ? cl2_near0(2.0 * omega) : cl2_nearpi(2.0 * beta), C;
    /* 2 omega + 2 theta reduced by the nearest multiple of pi among 0, pi, 2pi
     * with the offset formed from omega, beta, theta, eps directly. */
    double s = omega + theta;
    if (s <= M_PI / 3.0) C = cl2_near0(2.0 * s);
    else if (s <= 2.0 * M_PI / 3.0) C = cl2_nearpi(2.0 * (beta - theta));
    else if (s <= 4.0 * M_PI / 3.0) C = cl2_near0(2.0 * (omega - eps));
    else C = cl2_nearpi(2.0 * (beta + eps));
    return omega * x + 0.5 * ((A + c->cl2_2theta) - C);
}

double cm_imli2_exp(double x, double theta)
{
    cm_edge_consts c;
    cm_edge_consts_init(&c, theta);
    if (x <= 0) return imli2_nonpositive(x, &c);
    /* Inversion Li2(z) + Li2(1/z) = -pi^2/6 - log^2(-z)/2 gives
     * F(x) - F(-x) = x (pi - theta); both terms are >= 0, no cancellation. */
    return imli2_nonpositive(-x, &c) + x * c.eps;
}

double cm_edge_energy(double x, const cm_edge_consts *c)
{
    double ax = fabs(x);
    return 2.0 * imli2_nonpositive(-ax, c) + ax * c->eps;
}

double cm_edge_phi(double x, double theta)
{
    double h = sin(0.5 * theta);
    return atan2(sin(theta), expm1(x) + 2.0 * h * h);
}

double cm_edge_weight(double x, double theta)
{
    double sh = sinh(0.5 * x), h = sin(0.5 * theta);
    return sin(theta) / (2.0 * sh * sh + 2.0 * h * h);
}

void cm_edge_eval(double x, const cm_edge_consts *c, double *phi, double *phi_neg, double *w)
{
    /* cosh x - 1 = 2 sinh^2(x/2) = m^2 / (2 (1 + m)) with m = expm1(|x|):
     * no cancellation, and for x >= -1 m comes from the expm1 of f (cosh is
     * even; for x in [-1, 0) use 1 + expm1(x) = e^x >= 1/e, which keeps its
     * relative accuracy; below -1 it would not). For |x| > 709 e^|x|
     * overflows: w -> 0, f -> 0 or pi - theta. */
    double em = expm1(x);
    *phi = atan2(c->sin_theta, em + c->h2);
    *phi_neg = c->eps - *phi;
    double ch;
    if (x >= -1.0) {
        ch = em * em / (2.0 * (1.0 + em));
    } else {
        double ma = expm1(-x);
        ch = ma * ma / (2.0 * (1.0 + ma));
    }
    *w = c->sin_theta / ((isfinite(ch) ? ch : INFINITY) + c->h2);
}

/* Neumaier's compensated sum: the energy is a sum of ~3 nf terms of mixed
 * sign, and the line search compares values that differ by little. */
typedef struct { double s, c; } ksum;
static void ksum_add(ksum *k, double v)
{
    double t = k->s + v;
    if (fabs(k->s) >= fabs(v)) k->c += (k->s - t) + v;
    else k->c += (v - t) + k->s;
    k->s = t;
}

double cm_energy_value(const cm_tri *t, const double *theta, const double *rho)
{
    ksum S = {0, 0};
    for (int32_t f = 0; f < t->nf; f++) ksum_add(&S, 2.0 * M_PI * rho[f]);
    for (int32_t h = 0; h < 3 * t->nf; h++) {
        int32_t g = t->twin[h], k = h / 3;
        if (g < 0) {
            ksum_add(&S, -2.0 * ((PI_HI - theta[h]) + PI_LO) * rho[k]);
        } else if (h < g) {
            int32_t l = g / 3;
            cm_edge_consts c;
            cm_edge_consts_init(&c, theta[h]);
            ksum_add(&S, cm_edge_energy(rho[k] - rho[l], &c));
            ksum_add(&S, -c.eps * (rho[k] + rho[l]));
        }
    }
    return S.s + S.c;
}

void cm_energy_gradient(const cm_tri *t, const double *theta, const double *rho,
                        double *grad)
{
    for (int32_t f = 0; f < t->nf; f++) grad[f] = 2.0 * M_PI;
    for (int32_t h = 0; h < 3 * t->nf; h++) {
        int32_t g = t->twin[h], k = h / 3;
        if (g < 0) {
            grad[k] -= 2.0 * ((PI_HI - theta[h]) + PI_LO);
        } else if (h < g) {
            int32_t l = g / 3;
            double x = rho[k] - rho[l];
            grad[k] -= 2.0 * cm_edge_phi(x, theta[h]);
            grad[l] -= 2.0 * cm_edge_phi(-x, theta[h]);
        }
    }
}

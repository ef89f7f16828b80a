/* test_energy.c - cm_clausen and cm_imli2_exp (core/solve/energy.c) against the
 * 40-digit tables in shared/data/reference (skipped when absent; the
 * derivative and identity checks that need no data are in
 * test_energy_derivatives.c so that they always run).
 *
 * The tables give x and theta as 25-digit decimals; the functions see the
 * nearest doubles. Each row's tolerance therefore adds the first-order
 * effect of that input rounding, |dF/dx| dx + |dF/dtheta| dtheta, with dx,
 * dtheta = |decimal - double| measured through strtold (long double has
 * more digits on the platforms we build on; if it has not, half an ulp is
 * used as the bound). This matters at two places: x = 2 pi, where
 * Cl2' = -log|2 sin(x/2)| ~ 36 turns the 2.4e-16 rounding of 2 pi into
 * 9e-15; and theta = 3.14159, where F is ~ (pi - theta), whose relative
 * rounding is ~1e-10.
 *
 * Bounds: Cl2 within 1e-14 absolute; F within 1e-14 max(1, |F|) (F reaches
 * 94 at x = 30, whose ulp is 1.4e-14) and, for |F| < 1e-6, within 1e-13
 * relative.
 */
#include "energy.h"
#include "testlib.h"
#include <float.h>
#include <string.h>

/* |decimal - nearest double| for the number spelled s. */
static double input_rounding(const char *s)
{
    double d = strtod(s, NULL);
    if (LDBL_MANT_DIG > DBL_MANT_DIG) return (double)fabsl(strtold(s, NULL) - (long double)d);
    return 0.5 * (nextafter(fabs(d), INFINITY) - fabs(d));
}

/* Split a tab-separated line into at most n fields (in place). */
static int split_tabs(char *line, char **f, int n)
{
    int k = 0;
    char *p = line;
    while (k < n) {
        f[k++] = p;
        char *t = strchr(p, '\t');
        if (!t) break;
        *t = 0;
        p = t + 1;
    }
    return k;
}

/* Calls row(fields, nfields, user) for every data line; returns the count. */
static int for_each_row(const char *path, void (*row)(char **, int, void *), void *user)
{
    char *buf = cm_test_read_file(path, NULL);
    if (!buf) {
        fprintf(stderr, "cannot read %s\n", path);
        return 0;
    }
    int rows = 0;
    for (char *line = strtok(buf, "\r\n"); line; line = strtok(NULL, "\r\n")) {
        if (line[0] == '#' || line[0] == 'x' || line[0] == 0) continue; /* comment, header */
        char *f[4];
        int n = split_tabs(line, f, 4);
        row(f, n, user);
        rows++;
    }
    free(buf);
    return rows;
}

typedef struct { double max_abs, max_rel; } stats;

static void clausen_row(char **f, int n, void *user)
{
    stats *st = user;
    CHECK_EQ_INT(n, 2);
    if (n != 2) return;
    double x = strtod(f[0], NULL), ref = strtod(f[1], NULL);
    double slope = fabs(log(fabs(2.0 * sin(0.5 * x)))); /* |Cl2'(x)| */
    if (!isfinite(slope)) slope = 0; /* x = 0 exactly: no rounding either */
    double v = cm_clausen(x), e = fabs(v - ref);
    CHECK_NEAR(v, ref, 1e-14 + slope * input_rounding(f[0]));
    if (e > st->max_abs) st->max_abs = e;
}

static void imli2_row(char **f, int n, void *user)
{
    stats *st = user;
    CHECK_EQ_INT(n, 3);
    if (n != 3) return;
    double x = strtod(f[0], NULL), th = strtod(f[1], NULL), ref = strtod(f[2], NULL);
    /* dF/dx = f(-x); dF/dtheta = -log|1 - e^{x + i theta}|. */
    double s = sin(0.5 * th), em = expm1(x);
    double dfdx = fabs(cm_edge_phi(-x, th));
    double dfdth = fabs(0.5 * log(em * em + 4.0 * exp(x) * s * s));
    double inp = dfdx * input_rounding(f[0]) + dfdth * input_rounding(f[1]);
    double v = cm_imli2_exp(x, th), e = fabs(v - ref);
    CHECK_NEAR(v, ref, 1e-14 * fmax(1.0, fabs(ref)) + inp);
    if (fabs(ref) < 1e-6) {
        CHECK_NEAR(v, ref, 1e-13 * fabs(ref) + inp);
        double rel = (e > inp ? e - inp : 0.0) / fabs(ref); /* beyond the input rounding */
        if (rel > st->max_rel) st->max_rel = rel;
    }
    if (e / fmax(1.0, fabs(ref)) > st->max_abs) st->max_abs = e / fmax(1.0, fabs(ref));
}

int main(void)
{
    const char *dir = cm_test_shared_reference();
    if (!dir) {
        printf("test_energy: reference tables absent, skipped\n");
        return CM_TEST_SKIP;
    }
    char path[4096];
    stats cs = {0, 0}, fs = {0, 0};

    snprintf(path, sizeof path, "%s/clausen.tsv", dir);
    int nc = for_each_row(path, clausen_row, &cs);
    CHECK(nc >= 100); /* the table has 143 rows: a short read must fail */

    snprintf(path, sizeof path, "%s/imli2.tsv", dir);
    int nf = for_each_row(path, imli2_row, &fs);
    CHECK(nf >= 60); /* 72 rows */

    printf("clausen: %d rows, max abs error %.3g\n", nc, cs.max_abs);
    printf("imli2: %d rows, max error / max(1,|F|) %.3g, max relative error "
           "beyond input rounding for |F| < 1e-6: %.3g\n", nf, fs.max_abs, fs.max_rel);
    return cm_test_finish("test_energy");
}

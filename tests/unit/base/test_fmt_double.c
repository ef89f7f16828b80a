/* test_fmt_double.c - cm_format_g17 (core/base/fmt_double.c) is byte-identical
 * to snprintf's "%.17g": on 2 million doubles of random sign, mantissa and
 * binary exponent (the whole range, subnormals included), 1.5 million in the
 * fast range [1e-6, 1e16) where the integer path runs, every power of ten
 * and of two there with its two neighbours, and the special values. Any
 * difference is printed and counted; one is a failure. */
#include "fmt_double.h"
#include "testlib.h"
#include <float.h>
#include <stdint.h>
#include <string.h>

static uint64_t state = 0x9E3779B97F4A7C15ULL;
static uint64_t next_u64(void) /* xorshift64*: reproducible */
{
    state ^= state >> 12;
    state ^= state << 25;
    state ^= state >> 27;
    return state * 2685821657736338717ULL;
}

static int64_t mismatches = 0;
static int64_t compared = 0;

static void compare(double x)
{
    char a[32], b[32];
    int na = cm_format_g17(a, x), nb = snprintf(b, sizeof b, "%.17g", x);
    compared++;
    if (na != nb || strcmp(a, b) != 0) {
        if (mismatches < 10) fprintf(stderr, "fmt_double: %a: got '%s', printf '%s'\n", x, a, b);
        mismatches++;
    }
}

int main(void)
{
    for (int i = 0; i < 2000000; i++) { /* any bit pattern but NaN payloads */
        uint64_t u = next_u64();
        double x;
        memcpy(&x, &u, sizeof x);
        if (x != x) x = NAN;
        compare(x);
    }
    for (int i = 0; i < 1500000; i++) { /* the fast range, log-uniform */
        double t = (double)(next_u64() >> 11) / 9007199254740992.0; /* [0, 1) */
        double x = pow(10.0, -6.0 + 22.0 * t);
        compare(i % 2 ? x : -x);
    }
    for (int k = -8; k <= 17; k++) {
        double p = pow(10.0, k);
        compare(p);
        compare(nextafter(p, 0));
        compare(nextafter(p, INFINITY));
        compare(-p);
    }
    for (int k = -25; k <= 60; k++) {
        double p = ldexp(1.0, k);
        compare(p);
        compare(nextafter(p, 0));
        compare(nextafter(p, INFINITY));
    }
    const double special[] = {0.0, -0.0, INFINITY, -INFINITY, NAN, DBL_MIN, DBL_MAX, DBL_TRUE_MIN,
                              1e-6, 1e16, 0.1, 0.5, 1.0, 1.5, 123456789.0, 9007199254740991.0,
                              0.30000000000000004, 2.2250738585072014e-308};
    for (size_t i = 0; i < sizeof special / sizeof *special; i++) compare(special[i]);
    printf("fmt_double: %lld values compared, %lld differ\n", (long long)compared, (long long)mismatches);
    CHECK_EQ_INT(mismatches, 0);
    return cm_test_finish("fmt_double");
}

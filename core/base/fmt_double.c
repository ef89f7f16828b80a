/* fmt_double.c - "%.17g" by 128-bit integer arithmetic (fmt_double.h). */
#include "fmt_double.h"
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#ifdef __SIZEOF_INT128__
typedef unsigned __int128 u128;

static const uint64_t POW10[20] = {
    1ULL, 10ULL, 100ULL, 1000ULL, 10000ULL, 100000ULL, 1000000ULL, 10000000ULL,
    100000000ULL, 1000000000ULL, 10000000000ULL, 100000000000ULL, 1000000000000ULL,
    10000000000000ULL, 100000000000000ULL, 1000000000000000ULL, 10000000000000000ULL,
    100000000000000000ULL, 1000000000000000000ULL, 10000000000000000000ULL};

/* m 10^p / 2^s rounded to nearest, ties to even (printf's rounding in the
 * default mode), and in *trunc rounded down: m < 2^53, 0 <= p <= 22 (so
 * m 10^p < 2^127), 1 <= s <= 127. */
static uint64_t scaled(uint64_t m, int p, int s, uint64_t *trunc)
{
    u128 n = (u128)m * POW10[p > 19 ? 19 : p];
    if (p > 19) n *= POW10[p - 19];
    u128 d = n >> s, r = n - (d << s), half = (u128)1 << (s - 1);
    *trunc = (uint64_t)d;
    if (r > half || (r == half && (d & 1))) d++;
    return (uint64_t)d;
}

/* The 17 digits and decimal exponent of |x| (x in the fast range), or 0. */
static int digits17(double ax, uint64_t *digits, int *exp10)
{
    uint64_t bits;
    memcpy(&bits, &ax, sizeof bits);            /* a normal double (ax >= 1e-6) */
    int ex = (int)(bits >> 52) - 1022;          /* ax = m 2^(ex - 53) */
    uint64_t m = (bits & ((1ULL << 52) - 1)) | (1ULL << 52);
    int s = 53 - ex;                            /* ax = m / 2^s */
    /* floor(log10(ax)) from 2^(ex-1) <= ax < 2^ex: (ex - 1) log10(2), in
     * fixed point (78913 / 2^18); may be one low: checked below */
    int e10 = ((ex - 1) * 78913) >> 18;
    for (int tries = 0; tries < 3; tries++) {
        int p = 16 - e10;
        if (p < 0 || p > 22 || s < 1 || s > 127) return 0;
        uint64_t t, d = scaled(m, p, s, &t);
        /* The exponent is judged on the exact value (t <= it < t + 1): a
         * value just below 10^16 that rounds up to it belongs one lower. */
        if (t < POW10[16]) { e10--; continue; }
        if (t >= POW10[17]) { e10++; continue; }
        if (d == POW10[17]) { d = POW10[16]; e10++; } /* rounded up to the next power */
        *digits = d;
        *exp10 = e10;
        return 1;
    }
    return 0;
}

int cm_format_g17(char *out, double x)
{
    double ax = fabs(x);
    uint64_t d;
    int e10;
    if (!(ax >= 1e-6 && ax < 1e16) || !digits17(ax, &d, &e10)) return snprintf(out, 32, "%.17g", x);
    char s[17];
    uint32_t lo = (uint32_t)(d % 100000000U), hi = (uint32_t)(d / 100000000U); /* 9 + 8 digits */
    for (int i = 16; i >= 9; i--) { s[i] = (char)('0' + lo % 10); lo /= 10; }
    for (int i = 8; i >= 0; i--) { s[i] = (char)('0' + hi % 10); hi /= 10; }
    int nd = 17;
    while (nd > 1 && s[nd - 1] == '0') nd--;    /* %g drops trailing zeros */
    int n = 0;
    if (x < 0) out[n++] = '-';
    if (e10 < -4 || e10 >= 17) {                /* style e */
        out[n++] = s[0];
        if (nd > 1) {
            out[n++] = '.';
            memcpy(out + n, s + 1, (size_t)nd - 1);
            n += nd - 1;
        }
        n += snprintf(out + n, 8, "e%c%02d", e10 < 0 ? '-' : '+', e10 < 0 ? -e10 : e10);
        return n;
    }
    if (e10 >= 0) {                             /* style f, integer part first */
        memcpy(out + n, s, (size_t)e10 + 1);
        n += e10 + 1;
        if (nd > e10 + 1) {
            out[n++] = '.';
            memcpy(out + n, s + e10 + 1, (size_t)(nd - e10 - 1));
            n += nd - e10 - 1;
        }
    } else {                                    /* 0.000ddd */
        out[n++] = '0';
        out[n++] = '.';
        for (int i = 0; i < -e10 - 1; i++) out[n++] = '0';
        memcpy(out + n, s, (size_t)nd);
        n += nd;
    }
    out[n] = 0;
    return n;
}
#else
int cm_format_g17(char *out, double x) { return snprintf(out, 32, "%.17g", x); }
#endif

/* fmt_double.h - printf's "%.17g" for doubles, faster (internal).
 *
 * The OBJ writer prints every position and UV with 17 significant digits
 * (the shortest count that round-trips every double), and glibc's printf
 * takes about 450 ns a number for it: 1.2 s of the 1.8 s that writing a
 * 1.1M-face result took. For |x| in [1e-6, 1e16) this computes the same
 * correctly rounded digits exactly in 128-bit integer arithmetic (the
 * double is m 2^e; m 10^p fits 128 bits for p <= 22) and lays them out as
 * %g does; other values (zero, tiny, huge, not finite) go to snprintf. The
 * output is byte-identical to snprintf(out, 32, "%.17g", x) (tested on
 * millions of values, test_fmt_double).
 */
#ifndef CM_FMT_DOUBLE_H
#define CM_FMT_DOUBLE_H

/* Writes "%.17g" of x into out (room for 32 bytes, NUL-terminated);
 * returns the length. */
int cm_format_g17(char *out, double x);
#endif

/* testlib.h - minimal assertions that print both operands (after h2o/libuv). */
#ifndef CM_TESTLIB_H
#define CM_TESTLIB_H
#include <stdio.h>
#include <stdlib.h>
#include <math.h>

extern int cm_test_failures;
extern int cm_test_checks;

#define CHECK(cond) do { cm_test_checks++; if (!(cond)) { cm_test_failures++; \
    fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #cond); } } while (0)
#define CHECK_EQ_INT(a, b) do { long long a_ = (long long)(a), b_ = (long long)(b); cm_test_checks++; \
    if (a_ != b_) { cm_test_failures++; fprintf(stderr, "%s:%d: %s == %s failed: %lld vs %lld\n", \
    __FILE__, __LINE__, #a, #b, a_, b_); } } while (0)
#define CHECK_NEAR(a, b, tol) do { double a_ = (a), b_ = (b), t_ = (tol); cm_test_checks++; \
    if (!(fabs(a_ - b_) <= t_)) { cm_test_failures++; fprintf(stderr, \
    "%s:%d: |%s - %s| <= %s failed: %.17g vs %.17g (diff %.3g)\n", __FILE__, __LINE__, \
    #a, #b, #tol, a_, b_, fabs(a_ - b_)); } } while (0)
#define CHECK_LE(a, b) do { double a_ = (a), b_ = (b); cm_test_checks++; if (!(a_ <= b_)) { \
    cm_test_failures++; fprintf(stderr, "%s:%d: %s <= %s failed: %.17g vs %.17g\n", \
    __FILE__, __LINE__, #a, #b, a_, b_); } } while (0)

/* Print a summary and return the exit code for main(). */
int cm_test_finish(const char *suite);
/* Directory of the shared meshes, or NULL when absent (then skip: exit 77). */
const char *cm_test_shared_meshes(void);
const char *cm_test_shared_reference(void);
/* Read a whole file; malloc'd, NUL-terminated; NULL on failure. */
char *cm_test_read_file(const char *path, size_t *len);
#define CM_TEST_SKIP 77
#endif

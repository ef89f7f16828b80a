/* circlemap_error.h - filling a cm_error, for the library and for the
 * programs and api/ that report their own errors in the same struct. */
#ifndef CM_ERROR_H
#define CM_ERROR_H
#include "circlemap.h"

/* Set err (may be NULL) and return status, so that callers can write
 * `return cm_fail(err, CM_ERR_PARSE, line, index, "fmt", ...);`.
 * line is 0 and index -1 when not applicable. */
cm_status cm_fail(cm_error *err, cm_status status, int64_t line, int64_t index,
                  const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;

/* Clear err to CM_OK (may be NULL). */
void cm_error_clear(cm_error *err);

/* Monotonic wall clock, seconds. */
double cm_now(void);
#endif

/* text_buf.h - a growing text buffer for the writers (OBJ, atlas OBJ):
 * capacity doubles so appending is amortised O(1); numbers are appended
 * without printf (faces and coordinates are most of a file, and snprintf is
 * several times slower). Internal. */
#ifndef CM_TEXT_BUF_H
#define CM_TEXT_BUF_H
#include <stddef.h>
#include <stdint.h>

typedef struct cm_text_buf {
    char *p;            /* malloc'd, NUL-terminated once anything is written */
    size_t len, cap;
} cm_text_buf;

/* Make room for at least `need` more bytes (plus the NUL). 0, or -1 when
 * the allocation fails (the buffer is unchanged). */
int cm_text_reserve(cm_text_buf *b, size_t need);

/* Append the decimal form of a non-negative integer; room is reserved. */
void cm_text_uint(cm_text_buf *b, int64_t v);

/* Append "key x y ...\n" with every number as "%.17g" (fmt_double.h) and
 * terminate; room for the line (n <= 3 numbers: 100 bytes) is reserved. */
void cm_text_line(cm_text_buf *b, const char *key, const double *x, int n);
#endif

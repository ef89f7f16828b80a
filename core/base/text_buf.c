/* text_buf.c - the writers' growing text buffer (see text_buf.h). */
#include "text_buf.h"
#include "fmt_double.h"
#include <stdlib.h>
#include <string.h>

int cm_text_reserve(cm_text_buf *b, size_t need)
{
    if (b->len + need + 1 <= b->cap) return 0;
    size_t cap = b->cap ? b->cap : 4096;
    while (cap < b->len + need + 1) cap *= 2;
    char *p = realloc(b->p, cap);
    if (!p) return -1;
    b->p = p;
    b->cap = cap;
    return 0;
}

void cm_text_uint(cm_text_buf *b, int64_t v)
{
    char tmp[24];
    int n = 0;
    do { tmp[n++] = (char)('0' + v % 10); v /= 10; } while (v > 0);
    while (n > 0) b->p[b->len++] = tmp[--n];
}

void cm_text_line(cm_text_buf *b, const char *key, const double *x, int n)
{
    size_t k = strlen(key);
    memcpy(b->p + b->len, key, k);
    b->len += k;
    for (int i = 0; i < n; i++) {
        b->p[b->len++] = ' ';
        b->len += (size_t)cm_format_g17(b->p + b->len, x[i]);
    }
    b->p[b->len++] = '\n';
    b->p[b->len] = 0;
}

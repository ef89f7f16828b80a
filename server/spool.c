/* spool.c - upload bodies on disk and the in-flight cap (see spool.h). */
#define _GNU_SOURCE /* accept4, O_TMPFILE, mkostemp */
#include "spool.h"
#include "circlemap_error.h"
#include "util.h"
#include <errno.h>
#include <fcntl.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#define SPOOL_BUF (64u << 10)

struct srv_spool {
    int fd;
    char *buf;     /* SPOOL_BUF bytes not yet written */
    size_t used;
    uint64_t size; /* bytes appended, buffered ones included */
    void *map;
    size_t map_len;
    char dir[256];
};

cm_status srv_spool_open(const char *dir, srv_spool **out, cm_error *err)
{
    *out = NULL;
    srv_spool *s = calloc(1, sizeof *s);
    char *buf = malloc(SPOOL_BUF);
    if (!s || !buf) {
        free(s);
        free(buf);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for an upload buffer");
    }
    s->buf = buf;
    snprintf(s->dir, sizeof s->dir, "%s", dir);
    s->fd = open(dir, O_RDWR | O_TMPFILE | O_CLOEXEC, 0600);
    if (s->fd < 0 && (errno == EOPNOTSUPP || errno == EISDIR || errno == EINVAL)) {
        /* a file system without O_TMPFILE: a named file, unlinked at once */
        char path[512];
        snprintf(path, sizeof path, "%s/upload.XXXXXX", dir);
        s->fd = mkostemp(path, O_CLOEXEC);
        if (s->fd >= 0) unlink(path);
    }
    if (s->fd < 0) {
        int e = errno;
        cm_status st = cm_fail(err, srv_status_for_errno(e), 0, -1,
                               "cannot create an upload file in %s: %s", dir, strerror(e));
        free(s->buf);
        free(s);
        errno = e;
        return st;
    }
    *out = s;
    return CM_OK;
}

uint64_t srv_spool_size(const srv_spool *s) { return s ? s->size : 0; }

static cm_status flush(srv_spool *s, cm_error *err)
{
    size_t off = 0;
    while (off < s->used) {
        ssize_t n = write(s->fd, s->buf + off, s->used - off);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            int e = n < 0 ? errno : ENOSPC;
            return cm_fail(err, srv_status_for_errno(e), 0, -1,
                           "cannot write an upload file in %s: %s", s->dir, strerror(e));
        }
        off += (size_t)n;
    }
    s->used = 0;
    return CM_OK;
}

cm_status srv_spool_write(srv_spool *s, const void *data, size_t n, cm_error *err)
{
    const char *p = data;
    while (n) {
        size_t k = SPOOL_BUF - s->used < n ? SPOOL_BUF - s->used : n;
        memcpy(s->buf + s->used, p, k);
        s->used += k;
        s->size += k;
        p += k;
        n -= k;
        if (s->used == SPOOL_BUF) {
            cm_status st = flush(s, err);
            if (st) return st;
        }
    }
    return CM_OK;
}

cm_status srv_spool_map(srv_spool *s, const char **data, size_t *len, cm_error *err)
{
    *data = "";
    *len = 0;
    cm_status st = flush(s, err);
    if (st) return st;
    free(s->buf); /* the buffer's work is done */
    s->buf = NULL;
    if (s->size == 0) return CM_OK;
    if (s->size > SIZE_MAX) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "the upload is too large to map");
    void *m = mmap(NULL, (size_t)s->size, PROT_READ, MAP_PRIVATE, s->fd, 0);
    if (m == MAP_FAILED)
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "cannot map the %llu-byte upload: %s", (unsigned long long)s->size,
                       strerror(errno));
    s->map = m;
    s->map_len = (size_t)s->size;
    *data = m;
    *len = s->map_len;
    return CM_OK;
}

void srv_spool_free(srv_spool *s)
{
    if (!s) return;
    if (s->map) munmap(s->map, s->map_len);
    if (s->fd >= 0) close(s->fd);
    free(s->buf);
    free(s);
}

struct srv_inflight {
    int64_t cap;
    atomic_llong bytes;
};

srv_inflight *srv_inflight_create(int64_t cap)
{
    srv_inflight *f = calloc(1, sizeof *f);
    if (!f) return NULL;
    f->cap = cap;
    atomic_init(&f->bytes, 0);
    return f;
}

void srv_inflight_free(srv_inflight *f) { free(f); }

int srv_inflight_take(srv_inflight *f, int64_t n)
{
    long long cur = atomic_load(&f->bytes);
    do {
        if (f->cap > 0 && cur + n > f->cap) return -1;
    } while (!atomic_compare_exchange_weak(&f->bytes, &cur, cur + n));
    return 0;
}

void srv_inflight_give(srv_inflight *f, int64_t n) { atomic_fetch_sub(&f->bytes, n); }
int64_t srv_inflight_bytes(const srv_inflight *f) { return f ? atomic_load(&((srv_inflight *)f)->bytes) : 0; }
int64_t srv_inflight_cap(const srv_inflight *f) { return f ? f->cap : 0; }

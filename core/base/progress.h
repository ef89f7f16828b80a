/* progress.h - progress reports and cancellation between iterations (internal). */
#ifndef CM_PROGRESS_H
#define CM_PROGRESS_H
#include "circlemap.h"

typedef struct cm_progress {
    cm_progress_fn fn;  /* may be NULL */
    void *user;
} cm_progress;

/* Report; returns nonzero when the caller asked to cancel. p may be NULL. */
static inline int cm_progress_tick(const cm_progress *p, cm_stage s, double fraction)
{
    return (p && p->fn) ? p->fn(p->user, s, fraction) : 0;
}
#endif

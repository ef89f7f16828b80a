/* parallel.c - see parallel.h. A thread per call: the callers' halves
 * (Newton's evaluations on 100K+ edges) take milliseconds, thread start
 * and join some 50 microseconds, and no pool has to outlive a job. */
#include "parallel.h"
#include <pthread.h>

typedef struct second_half {
    void (*half)(void *, int);
    void *ctx;
} second_half;

static void *run_second(void *arg)
{
    second_half *s = arg;
    s->half(s->ctx, 1);
    return NULL;
}

void cm_run_halves(void (*half)(void *ctx, int part), void *ctx)
{
    second_half s = {half, ctx};
    pthread_t t;
    if (pthread_create(&t, NULL, run_second, &s) != 0) {
        half(ctx, 0);
        half(ctx, 1);
        return;
    }
    half(ctx, 0);
    pthread_join(t, NULL);
}

/* parallel.h - a loop split into two fixed halves, run on two threads
 * (internal).
 *
 * The split is the caller's and never depends on the machine: the same
 * halves are combined in the same order whether the second thread ran or
 * not, so results are the same bits on one core or two (the pipeline's
 * determinism).
 */
#ifndef CM_PARALLEL_H
#define CM_PARALLEL_H

/* Calls half(ctx, 1) on a new thread and half(ctx, 0) on the calling one,
 * and returns when both have returned. If no thread can be started, both
 * run on the calling thread (0, then 1). half must not touch what the
 * other half writes. */
void cm_run_halves(void (*half)(void *ctx, int part), void *ctx);

#endif

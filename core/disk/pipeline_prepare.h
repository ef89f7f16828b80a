/* pipeline_prepare.h - the work cm_parameterize hands to a second core
 * (internal to pipeline*.c).
 *
 * One helper thread at a time, in two phases: Newton's symbolic analysis
 * (cm_newton_prepare) while the angle QP runs, then the harmonic
 * interior's factorization (cm_harmonic_create) while Newton, the layout
 * and the assembly run. Each phase's inputs are borrowed and must stay
 * unchanged until its result is taken or cm_prepare_free has run; its
 * result is the object's until taken. A thread that cannot start is no
 * error: Newton then analyses itself, and the harmonic factorization is
 * made when it is taken.
 */
#ifndef CM_PIPELINE_PREPARE_H
#define CM_PIPELINE_PREPARE_H
#include "harmonic.h"
#include "sparse.h"
#include "tri.h"
#include <pthread.h>

typedef struct cm_prepare {
    pthread_t thread;
    int running;
    int phase;                 /* what the thread does: 0 Newton's analysis, 1 the harmonic */
    const cm_tri *t;           /* phase 0 in: the solver's triangulation */
    cm_sparse *analysis;       /* phase 0 out (NULL if it failed: Newton analyses itself) */
    const double *pos;         /* phase 1 in: the output's positions (3*nv), */
    int32_t nv, nf;
    const int32_t *tri;        /* faces (3*nf) */
    const uint8_t *fixed;      /* and fixed vertices (the boundary loop) */
    cm_harmonic *harm;         /* phase 1 out */
    cm_status harm_status;     /* its creation's status, and error */
    cm_error harm_err;
} cm_prepare;

/* p zeroed. Starts Newton's analysis of t, if t is large enough for it to
 * be worth a thread (PREPARE_MIN_FACES). */
void cm_prepare_analysis_start(cm_prepare *p, const cm_tri *t);
/* Wait for the running phase, if any. */
void cm_prepare_join(cm_prepare *p);
/* After the analysis phase was joined: its result, NULL if none (the
 * caller owns it). */
cm_sparse *cm_prepare_take_analysis(cm_prepare *p);
/* After the analysis phase was joined: start the harmonic factorization
 * of the faces tri[3*nf] over pos[3*nv] with fixed[nv] fixed. */
void cm_prepare_harmonic_start(cm_prepare *p, const double *pos, int32_t nv, const int32_t *tri,
                               int32_t nf, const uint8_t *fixed);
/* Join the harmonic phase and hand its factorization to the caller (who
 * frees it); made here if the thread did not start. On failure *out is
 * NULL and err is the creation's. */
cm_status cm_prepare_take_harmonic(cm_prepare *p, cm_harmonic **out, cm_error *err);
/* Join, free what was not taken, zero p. Accepts a zeroed p. */
void cm_prepare_free(cm_prepare *p);
#endif

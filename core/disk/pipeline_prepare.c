/* pipeline_prepare.c - the second core's share of cm_parameterize: Newton's
 * analysis during the angle QP, the harmonic factorization during Newton
 * (see pipeline_prepare.h for the protocol).
 *
 * The Newton Hessian's analysis depends on the triangulation only, and
 * the harmonic interior's factorization on the 3D mesh only, so they run on
 * the second core: the analysis during the angle QP (which, like it, only
 * reads the solver's triangulation; on 1.1M faces it took 1.5 s of Newton's
 * 7), the harmonic factorization (1.1 s at 363K faces) during Newton and the
 * layout, which only read the output's faces and positions as it does. Not
 * during the QP: its factor (~450 MB at 1.1M faces) on top of the QP's peak
 * took the whole run from 1.39 to 1.85 GB there; after the QP, 1.39 -> ~1.6
 * GB (measured, see the README).
 */
#include "pipeline_prepare.h"
#include "newton.h"
#include <assert.h>
#include <string.h>

#define PREPARE_MIN_FACES 10000 /* Newton: below, the analysis costs less than a thread is worth */

static void *prepare_main(void *arg)
{
    cm_prepare *p = arg;
    cm_error e;
    memset(&e, 0, sizeof e);
    if (p->phase == 0 && cm_newton_prepare(p->t, &p->analysis, &e) != CM_OK) p->analysis = NULL;
    if (p->phase == 1)
        p->harm_status = cm_harmonic_create(p->pos, p->nv, p->tri, p->nf, p->fixed, &p->harm, &p->harm_err);
    return NULL;
}

static void start(cm_prepare *p, int phase)
{
    assert(!p->running);
    p->phase = phase;
    if (pthread_create(&p->thread, NULL, prepare_main, p) == 0) p->running = 1;
}

void cm_prepare_analysis_start(cm_prepare *p, const cm_tri *t)
{
    p->t = t;
    /* Newton's analysis is worth a thread only where it is a large part of the run. */
    if (t->nf >= PREPARE_MIN_FACES) start(p, 0);
}

void cm_prepare_join(cm_prepare *p)
{
    if (!p->running) return;
    pthread_join(p->thread, NULL);
    p->running = 0;
}

cm_sparse *cm_prepare_take_analysis(cm_prepare *p)
{
    assert(!(p->running && p->phase == 0));
    cm_sparse *a = p->analysis;
    p->analysis = NULL;
    return a;
}

void cm_prepare_harmonic_start(cm_prepare *p, const double *pos, int32_t nv, const int32_t *tri,
                               int32_t nf, const uint8_t *fixed)
{
    p->pos = pos;
    p->nv = nv;
    p->tri = tri;
    p->nf = nf;
    p->fixed = fixed;
    start(p, 1);
}

cm_status cm_prepare_take_harmonic(cm_prepare *p, cm_harmonic **out, cm_error *err)
{
    *out = NULL;
    cm_prepare_join(p);
    cm_status s = p->harm_status;
    if (s != CM_OK) {
        if (err) *err = p->harm_err;
        return s;
    }
    if (!p->harm && (s = cm_harmonic_create(p->pos, p->nv, p->tri, p->nf, p->fixed, &p->harm, err)) != CM_OK)
        return s; /* the thread did not start */
    *out = p->harm;
    p->harm = NULL;
    return CM_OK;
}

void cm_prepare_free(cm_prepare *p)
{
    cm_prepare_join(p);
    cm_sparse_free(p->analysis);
    cm_harmonic_free(p->harm);
    memset(p, 0, sizeof *p);
}

/* error.c - cm_error filling, status names and the clock. */
#include "circlemap_error.h"
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

cm_status cm_fail(cm_error *err, cm_status status, int64_t line, int64_t index,
                  const char *fmt, ...)
{
    if (err) {
        va_list ap;
        err->status = status;
        err->line = line;
        err->index = index;
        va_start(ap, fmt);
        vsnprintf(err->message, sizeof err->message, fmt, ap);
        va_end(ap);
    }
    return status;
}

void cm_error_clear(cm_error *err)
{
    if (err) {
        err->status = CM_OK;
        err->index = -1;
        err->line = 0;
        err->message[0] = 0;
    }
}

double cm_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

const char *cm_status_name(cm_status s)
{
    switch (s) {
    case CM_OK: return "ok";
    case CM_ERR_NOMEM: return "out_of_memory";
    case CM_ERR_IO: return "io";
    case CM_ERR_PARSE: return "parse";
    case CM_ERR_EMPTY: return "empty";
    case CM_ERR_INDEX_RANGE: return "index_out_of_range";
    case CM_ERR_NONFINITE: return "nonfinite_coordinate";
    case CM_ERR_DEGENERATE_FACE: return "degenerate_face";
    case CM_ERR_NONMANIFOLD_EDGE: return "nonmanifold_edge";
    case CM_ERR_NONMANIFOLD_VERTEX: return "nonmanifold_vertex";
    case CM_ERR_ORIENTATION: return "inconsistent_orientation";
    case CM_ERR_COMPONENTS: return "several_components";
    case CM_ERR_BOUNDARY_LOOPS: return "several_boundary_loops";
    case CM_ERR_CLOSED: return "closed_surface";
    case CM_ERR_NOT_DISK: return "not_a_disk";
    case CM_ERR_BAD_OPTION: return "bad_option";
    case CM_ERR_INFEASIBLE: return "infeasible";
    case CM_ERR_NOT_CONVERGED: return "not_converged";
    case CM_ERR_CANCELED: return "canceled";
    case CM_ERR_UNSUPPORTED: return "unsupported";
    case CM_ERR_INTERNAL: return "internal";
    case CM_ERR_FOLDED: return "folded";
    case CM_ERR_NO_SPACE: return "insufficient_storage";
    }
    return "unknown";
}

const char *cm_stage_name(cm_stage s)
{
    static const char *names[CM_STAGE_COUNT] = {
        "topology", "intrinsic", "angles", "energy", "layout", "repair", "statistics"};
    return (s >= 0 && s < CM_STAGE_COUNT) ? names[s] : "unknown";
}

const char *cm_boundary_name(cm_boundary_kind k)
{
    static const char *names[] = {"natural", "curvature", "polygon", "rectangle", "disk"};
    return ((int)k >= 0 && (int)k < (int)(sizeof names / sizeof *names)) ? names[k] : "unknown";
}

/* quality: quality flags of a grown clone (include/folia/quality.h). */
#include "folia/quality.h"

static void add_relaxation(fol_clone_quality *q, const fol_relax_stats *st, int step)
{
    if (st->capped && q->capped++ == 0)
        q->capped_step = step;
    if (st->max_move > q->max_move) {
        q->max_move = st->max_move;
        q->max_move_step = step;
    }
}

void fol_clone_quality_of(const fol_step_record *h, size_t len, double max_move,
                          fol_clone_quality *q)
{
    *q = (fol_clone_quality){0, 0, 0, -1, 0.0, 0, 0u};
    for (size_t i = 0; i < len; i++) {
        add_relaxation(q, &h[i].relax_growth, h[i].step);
        add_relaxation(q, &h[i].relax_division, h[i].step);
    }
    /* The division relaxation's counts describe the state after the step (sim.c copies
     * the growth relaxation's when nothing divided). */
    const fol_relax_stats *end = &h[len - 1].relax_division;
    q->detached = end->unbonded;
    q->lost_markers = end->unbonded_markers;
    q->flags = (q->detached ? FOL_QUALITY_DETACHED : 0u) | (q->capped ? FOL_QUALITY_CAPPED : 0u) |
               (q->max_move > max_move ? FOL_QUALITY_MOVED : 0u) |
               (q->lost_markers ? FOL_QUALITY_LOST_MARKER : 0u);
}

const char *fol_quality_flag_name(int i)
{
    static const char *const names[FOL_QUALITY_NFLAGS] = {"detached", "capped", "moved",
                                                          "lost_marker"};
    return i >= 0 && i < FOL_QUALITY_NFLAGS ? names[i] : "?";
}

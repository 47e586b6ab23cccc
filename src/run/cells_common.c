/* cells_common: what the cells stage's drivers share (run/cells_common.h). */
#include "run/cells_common.h"

#include <stdio.h>

double fol_cells_start(const fol_params *p)
{
    size_t b = (size_t)p->cells.block_n;
    return p->cells.initial == FOL_INIT_SINGLE ? 1.0 : (double)(b * b * b);
}

double fol_cells_target(const fol_params *p, double n0)
{
    double t = 0;
    if (p->cells.stop_cells > 0)
        t = (double)p->cells.stop_cells;
    if (p->cells.stop_factor > 0 && (t == 0 || p->cells.stop_factor * n0 < t))
        t = p->cells.stop_factor * n0;
    return t;
}

double fol_cells_clone_cost(const fol_params *p)
{
    double n0 = fol_cells_start(p), n = fol_cells_target(p, n0);
    return n > n0 ? fol_progress_clone_work(n0, n) : p->cells.max_steps;
}

int fol_stage_count_capped_step(run_ctx *x, fol_progress *bar, int ki, int ci, const fol_step_record *rec)
{
    int c = rec->relax_growth.capped + rec->relax_division.capped;
    if (c && x->o->progress) {
        fol_progress_break(bar); /* the warning on its own line */
        fprintf(x->o->progress, "%s%swarning: kappa %g clone %d step %d: relaxation reached max_iter (residual %.3g)\n",
                FOL_RUN_TAG(x->o), x->p->cells.kappa[ki], ci, rec->step,
                rec->relax_growth.capped ? rec->relax_growth.residual : rec->relax_division.residual);
    }
    return c;
}

int fol_stage_count_capped(run_ctx *x, fol_progress *bar, int ki, int ci, const fol_step_record *h, size_t n)
{
    int capped = 0;
    for (size_t i = 0; i < n; i++) /* the initial relaxation (step 0) too */
        capped += fol_stage_count_capped_step(x, bar, ki, ci, &h[i]);
    return capped;
}

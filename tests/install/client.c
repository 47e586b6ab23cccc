/* A program outside the project, built against the installed folia (headers from
 * include/folia, libfolia.so through pkg-config): it may call only what the library
 * exports.  It checks two answers against independent ones and exits non-zero if either
 * is off:
 *  - the wrinkling onset of a stiff film (mu_f/mu_s = 1000, uniaxial compression) against
 *    the small-strain asymptote eps_c = (1/4) (3 mu_s/mu_f)^(2/3), k h = (3 mu_s/mu_f)^(1/3)
 *    (Allen 1969; the finite-strain onset differs from it by well under 2 % there);
 *  - a clone grown from one cell to its stop rule: the history's cell counts never
 *    decrease, each step adds its divisions, and the clone ends at or above the target. */
#include <math.h>
#include <stdio.h>

#include "folia/scene.h"
#include "folia/sim.h"
#include "folia/stability.h"

static int check_onset(void)
{
    fol_stab_params sp;
    fol_stab_defaults(&sp);
    sp.mu_ratio = 1000;
    fol_onset o;
    fol_error err = {0};
    if (fol_stability_onset(&sp, FOL_PATH_ETA, 1.0, 1, &o, &err)) {
        fprintf(stderr, "client: onset failed: %s\n", err.msg);
        return 1;
    }
    double eps = 0.25 * pow(3.0 / sp.mu_ratio, 2.0 / 3.0), kh = cbrt(3.0 / sp.mu_ratio);
    printf("client: onset eps_xx %.6g (asymptote %.6g), kh %.6g (asymptote %.6g), mode %s\n", o.eps_xx, eps, o.kh,
           kh, fol_mode_name(o.mode));
    return !(fabs(o.eps_xx / eps - 1) < 0.02 && fabs(o.kh / kh - 1) < 0.02);
}

static int check_clone(void)
{
    fol_params p;
    fol_params_defaults(&p);
    p.cells.stop_cells = 24;
    p.cells.stop_factor = 0;
    fol_sim *s = NULL;
    fol_error err = {0};
    if (fol_sim_create(&s, &p, 0, 0, &err)) {
        fprintf(stderr, "client: sim failed: %s\n", err.msg);
        return 1;
    }
    int bad = 0;
    while (!bad && !fol_sim_finished(s)) {
        fol_step_record rec;
        if (fol_sim_step(s, &rec, &err)) {
            fprintf(stderr, "client: step failed: %s\n", err.msg);
            bad = 1;
        }
    }
    const fol_step_record *h = fol_sim_history(s);
    size_t n = fol_sim_history_len(s);
    for (size_t i = 1; !bad && i < n; i++)
        bad = h[i].cells != h[i - 1].cells + (size_t)h[i].divisions;
    size_t cells = fol_sim_clone(s)->n;
    printf("client: clone of %zu cells after %zu steps (target %ld)\n", cells, n - 1, p.cells.stop_cells);
    bad = bad || cells < (size_t)p.cells.stop_cells || cells != h[n - 1].cells;
    fol_sim_destroy(s);
    return bad;
}

int main(void)
{
    int bad = check_onset();
    bad |= check_clone();
    puts(bad ? "client: FAILED" : "client: ok");
    return bad;
}

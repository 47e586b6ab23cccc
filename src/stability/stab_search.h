/* folia: the stability stage's onset search for another model of the bilayer (internal).
 *
 * fol_stability_onset finds the least load along a path at which det Q (eqn 48) vanishes
 * for some wave vector: a coarse grid on (log|k|h, angle), Nelder-Mead, then the snap to
 * an axis or the diagonal and the tie rule (src/stability/stability.c).  The same search
 * runs on any function f of the stretches and the wave vector that has one sign wherever
 * the bilayer is stable (the sign of f(1, 1, 1, 1, 0), the unstrained state) and changes
 * it where a wave vector becomes unstable: the reduced tissue model
 * (src/tissue/tissue_reduced.c) passes the determinant of its through-thickness stiffness. */
#ifndef FOLIA_STAB_SEARCH_H
#define FOLIA_STAB_SEARCH_H

#include "folia/stability.h"

typedef struct stab_model {
    /* f at stretches (lambda, eta) (eps = 1 - stretch along the path), wave vector of
     * |.| h = H in direction (c, s) (kh = H c, rho_h = H s); non-finite: an error.  Called
     * from several threads at once (threads > 1): it must not write ctx. */
    double (*f)(double lambda, double eta, double H, double c, double s, const void *ctx);
    const void *ctx;
} stab_model;

/* fol_stability_onset with the model's function in place of det Q (p: its tolerances,
 * grid; p->mu_ratio enters only the messages). */
int stab_onset_model(const fol_stab_params *p, const stab_model *model, int path, double value, int threads,
                     fol_onset *out, fol_error *err);

/* fol_stability_critical likewise: the first root along the path of the fixed wave
 * vector (kh, rho_h). */
int stab_critical_model(const fol_stab_params *p, const stab_model *model, int path, double value, double kh,
                        double rho_h, fol_onset *out, fol_error *err);

#endif

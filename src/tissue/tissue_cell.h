/* folia: the tissue model's cell and onset search, shared by the onset's files
 * (src/tissue/tissue_mesh.c, tissue_assemble.c, tissue_step.c, tissue_gather.c,
 * tissue_onset.c) and src/tissue/tissue_post.c (the continuation past it).  Internal:
 * PETSc types. */
#ifndef FOLIA_TISSUE_CELL_H
#define FOLIA_TISSUE_CELL_H

#include <petscdmda.h>
#include <petscsnes.h>

#include "tissue/spline.h"
#include "folia/tissue.h"
#include "tissue/tissue_column.h"
#include "tissue/tissue_curved.h"
#include "tissue/tissue_elem.h"
#include "tissue/tissue_snapshot.h"

typedef struct cell {
    const fol_tissue_params *par;
    int d, p, nb;            /* dimension, degree, basis functions per element */
    fol_spline sx, sy, sz;   /* X1, X2 (periodic; X2 only in 3-D), X3 (open, bottom at -D, top at h = 1) */
    double Lx, Ly, L, D;     /* cell widths, wavelength, substrate depth (reference) */
    int *layer;              /* per X3 element: TISSUE_FILM or TISSUE_SUBSTRATE */
    int nqs, nqb;            /* quadrature points per element: shear, bulk rule */
    fol_tissue_qp *qs, *qb;  /* per X3 element (all X1 elements are alike) */
    int curved;              /* tissue.geometry = cylinder: cqs, cqb instead of qs, qb */
    fol_tissue_arc arc;
    fol_tissue_cqp *cqs, *cqb;
    /* load state */
    double Fbar[9];
    fol_tissue_mat mat[2];
    double g[3];             /* growth of the growing layers (X1, X2, X3) */
    double eps_yy;
    /* PETSc objects */
    DM da;
    Mat K;
    Vec r;
    Vec f_imp;               /* a constant force subtracted from the residual (NULL: none) */
    SNES snes;
    KSP kin;                 /* LDL^T factor of K for the inertia (and Newton's preconditioner) */
    Mat J;                   /* Newton's tangent when the preconditioner is lagged (else K) */
    int domain_error;
    long newton_its;
    int steps;
    fol_tissue_result *out;  /* its history gets each converged load step (NULL: none) */
} cell;

typedef struct search {
    double t_lo, t_hi;
    PetscInt nneg_hi;    /* negative eigenvalues at t_hi */
    Vec u_lo, u_hi, u;   /* after the search: u is the mode at t_hi */
    Vec v;               /* secant du/dt of the last two stable states (the predictor) */
    double fail_t;       /* load of a failed Newton solve */
    const char *why;     /* its SNES reason */
    int next;            /* the load-step list's next entry */
    int factor_hi;       /* the last inertia factor is of the state at t_hi (else at t_lo) */
    const tissue_hooks *hooks; /* NULL: none */
    fol_error *err;      /* where the save hook's error goes */
    int stopped;         /* a poll asked to stop; the point was saved */
    int hook_rc;         /* the save hook's error code (its message in *err) */
    double t_start, seconds0; /* this run's start (MPI_Wtime) and the point's wall time before it */
} search;

/* ---- src/tissue/tissue_onset.c: the onset search ---- */

/* The onset of p into *out (and field, if not NULL) with the cell and search left alive
 * (tissue_close frees them, also after an error). */
int tissue_open(const fol_tissue_params *p, fol_tissue_result *out, fol_tissue_field *field, cell *c, search *s,
                const tissue_hooks *h, fol_error *err);
void tissue_close(cell *c, search *s);
/* MUMPS's first factor as every search takes it, at t = 0 and u = 0 (z: zeroed) */
PetscErrorCode tissue_first_factor(cell *c, Vec z);

/* A finished onset of the cell of cell_p (the mirrored parameters when mirrored): model,
 * the plane strain's unresolved modes, back in the point's axes. */
void tissue_cell_answered(const fol_tissue_params *cell_p, int mirrored, fol_tissue_result *out);

/* ---- src/tissue/tissue_petsc.c: the PETSc session ---- */

/* FOL_ENUMERIC for PETSc error ierr while doing `what`, with PETSc's first message */
int tissue_petsc_fail(fol_error *err, PetscErrorCode ierr, const char *what);

/* ---- src/tissue/tissue_mesh.c: the cell, its mesh and its load ---- */

/* The cell of p without its PETSc objects (splines, quadrature; out: the analytical
 * onset): tissue_build's first part. */
int tissue_mesh_build(const fol_tissue_params *p, fol_tissue_result *out, cell *c, fol_error *err);
/* the cell's objects freed (tissue_build's inverse; tissue_close calls it) */
void tissue_cell_free(cell *c);
void tissue_set_load(cell *c, double t);

/* ---- src/tissue/tissue_assemble.c: residual and tangent ---- */

PetscErrorCode tissue_form(cell *c, Vec X, Vec F, Mat J);

/* ---- src/tissue/tissue_step.c: the solvers and a load step ---- */

/* The cell of p set up (tissue_mesh_build, then its DMDA, tangent, residual, SNES and the
 * inertia's KSP), no search; tissue_close frees it. */
int tissue_build(const fol_tissue_params *p, fol_tissue_result *out, cell *c, fol_error *err);
PetscErrorCode tissue_newton(cell *c, double t, Vec from, Vec v, double dt, Vec x, int *ok, const char **why);
PetscErrorCode tissue_inertia(cell *c, Vec x, PetscInt *nneg);
/* smallest of the few eigenvalues of the tangent at x nearest zero, its vector into v
 * (if v); *ok = 0: none converged */
PetscErrorCode tissue_smallest_eig(cell *c, Vec x, double *lam, Vec v, int *ok);

/* ---- src/tissue/tissue_gather.c: the cell's vectors on rank 0 ---- */

/* v in natural ordering on rank 0 (*seq: the whole vector there, empty elsewhere);
 * VecDestroy it */
PetscErrorCode tissue_gather(cell *c, Vec v, Vec *seq);
/* the natural-ordered a (rank 0; read there only) into v: tissue_gather's inverse */
PetscErrorCode tissue_scatter(cell *c, const double *a, Vec v);
/* After a converged load step: the hooks' poll and, when asked, snap with the vectors v
 * gathered on rank 0 to the save hook; sets s->stopped or s->hook_rc */
PetscErrorCode tissue_checkpoint(cell *c, search *s, tissue_snapshot *snap, Vec v[TISSUE_SNAP_VECS]);
/* 0 when snap can continue this cell (built: tissue_build's result) in phase, else
 * FOL_EINPUT saying what does not fit */
int tissue_snapshot_fits(const cell *c, const fol_tissue_result *built, const tissue_snapshot *snap, int phase,
                         fol_error *err);
/* (max - min) / 2 of the top surface's normal displacement of the natural-ordered
 * coefficients a (rank 0), on 8 points per element each in-plane way */
double tissue_top_amplitude(const cell *c, const PetscScalar *a);
/* dominant Fourier indices of the top's normal displacement of v, and its energy share */
PetscErrorCode tissue_top_fourier(cell *c, Vec v, int m_out[2], double *frac_out);

#endif

/* folia: one-dimensional B-spline spaces for the tissue model (pure C, no PETSc).
 *
 * A space is a knot vector and its degree p; the tissue patch is a tensor product of
 * such spaces.  Two kinds: periodic and uniform (the in-plane directions of a cell: the
 * basis wraps, n_basis = n_el), and open (clamped ends, so the end coefficients are the
 * boundary values) with interior breakpoints of chosen multiplicity: multiplicity p at
 * the film/substrate interface makes the basis only C0 there, so the displacement
 * gradient may jump with the shear modulus.
 *
 * Elements are the non-empty knot spans.  Element e carries the p + 1 basis functions
 * first[e] .. first[e] + p (for a periodic space taken modulo n_basis). */
#ifndef FOLIA_SPLINE_H
#define FOLIA_SPLINE_H

#include "folia/error.h"

#define FOL_SPLINE_MAX_P 4

typedef struct fol_spline {
    int p;          /* degree, 1 .. FOL_SPLINE_MAX_P */
    int periodic;   /* 1: uniform periodic on [0, length) */
    int n_knots;    /* entries of U */
    double *U;      /* knot vector (periodic: extended by p knots on each side) */
    int n_basis;    /* distinct basis functions (periodic: = n_el) */
    int n_el;       /* non-empty knot spans */
    int *span;      /* knot span index of each element: U[span] < U[span + 1] */
    int *first;     /* first basis function of each element (span - p; unwrapped) */
} fol_spline;

/* Uniform periodic space of degree p on [0, length) with n_el >= p + 1 elements. */
int fol_spline_periodic(fol_spline *s, int p, double length, int n_el, fol_error *err);

/* Open (clamped) space of degree p on breakpoints x[0] < x[1] < ... < x[n_x - 1]
 * (n_x >= 2); interior breakpoint i (0 < i < n_x - 1) has multiplicity mult[i] in
 * [1, p] (mult may be NULL: all 1, a C^(p-1) basis).  Ends have multiplicity p + 1. */
int fol_spline_open(fol_spline *s, int p, const double *x, const int *mult, int n_x, fol_error *err);

void fol_spline_free(fol_spline *s);

/* Lower and upper end of element e. */
double fol_spline_el_lo(const fol_spline *s, int e);
double fol_spline_el_hi(const fol_spline *s, int e);

/* The p + 1 non-zero basis functions of element e and their first derivatives at x
 * (x inside the element's span, ends included): N[a], dN[a] belong to basis function
 * first[e] + a.  dN may be NULL. */
void fol_spline_eval(const fol_spline *s, int e, double x, double *N, double *dN);

/* Element containing x (the last one for x at the right end; periodic: x wrapped). */
int fol_spline_find_el(const fol_spline *s, double x);

/* Gauss-Legendre rule of n points (1 .. 8) on [0, 1]: points x[], weights w[]. */
int fol_gauss_legendre(int n, double *x, double *w);

#endif

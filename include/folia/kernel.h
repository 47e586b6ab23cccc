/* folia: the force kernel of the relaxation loop (src/cells/peri_kernels.c).  Every kernel
 * gives bitwise the same results; they differ in speed only.  The command chooses one from
 * FOLIA_KERNEL=portable|avx2|avx512 (fol_run_options.kernel, fol_relax_params.kernel). */
#ifndef FOLIA_KERNEL_H
#define FOLIA_KERNEL_H

#include "folia/api.h"

/* Kernels of the bound passes, in order: a CPU that runs one runs those before it. */
enum { FOL_KERNEL_AUTO = 0, FOL_KERNEL_PORTABLE = 1, FOL_KERNEL_AVX2 = 2, FOL_KERNEL_AVX512 = 3 };

/* The kernel a request `want` runs on this CPU: want itself, or with FOL_KERNEL_AUTO (or one
 * the CPU cannot run) the best the CPU runs. */
FOL_API int fol_peri_kernel_resolve(int want);
/* Its name: "portable", "avx2" or "avx512". */
FOL_API const char *fol_peri_kernel_name(int kernel);
/* The kernel of that name, or FOL_KERNEL_AUTO for any other string. */
FOL_API int fol_peri_kernel_from_name(const char *name);

#endif

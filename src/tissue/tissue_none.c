/* folia: the tissue stage in a build without PETSc and SLEPc (meson -Dtissue=disabled,
 * or auto without petsc-dev / slepc-dev): every entry point says so. */
#include "folia/tissue.h"
#include "tissue/tissue_snapshot.h"

static int unavailable(fol_error *err)
{
    return fol_error_set(err, FOL_EINPUT,
                         "tissue: this folia was built without the tissue stage (PETSc and SLEPc); install "
                         "petsc-dev and slepc-dev (scripts/install-deps.sh) and reconfigure with -Dtissue=enabled");
}

int fol_tissue_available(void) { return 0; }
int fol_tissue_is_root(void) { return 1; }
int fol_tissue_init(fol_error *err) { return unavailable(err); }
int fol_tissue_initialized(void) { return 0; }
void fol_tissue_field_free(fol_tissue_field *f) { (void)f; }
void fol_tissue_finalize(void) {}

int fol_tissue_onset(const fol_tissue_params *p, fol_tissue_result *out, fol_error *err)
{
    return fol_tissue_onset_field(p, out, NULL, err);
}

int fol_tissue_onset_progress(const fol_tissue_params *p, fol_tissue_progress_fn fn, void *ctx,
                              fol_tissue_result *out, fol_error *err)
{
    (void)fn;
    (void)ctx;
    return fol_tissue_onset_field(p, out, NULL, err);
}

int fol_tissue_onset_field(const fol_tissue_params *p, fol_tissue_result *out, fol_tissue_field *field,
                           fol_error *err)
{
    (void)p;
    (void)out;
    (void)field;
    return unavailable(err);
}

int fol_tissue_postbuckle(const fol_tissue_params *p, double from, double to, int nsteps, double amplitude,
                          fol_tissue_result *onset, fol_tissue_post_step *steps, fol_tissue_frame_fn frame, void *ctx,
                          fol_error *err)
{
    (void)p, (void)from, (void)to, (void)nsteps, (void)amplitude, (void)onset, (void)steps, (void)frame, (void)ctx;
    return unavailable(err);
}

int fol_tissue_postbuckle_field(const fol_tissue_params *p, double from, double to, int nsteps, double amplitude,
                                fol_tissue_result *onset, fol_tissue_field *field, fol_tissue_post_step *steps,
                                fol_tissue_frame_fn frame, void *ctx, fol_error *err)
{
    (void)field;
    return fol_tissue_postbuckle(p, from, to, nsteps, amplitude, onset, steps, frame, ctx, err);
}

int tissue_onset_hooked(const fol_tissue_params *p, const tissue_hooks *h, fol_tissue_result *out,
                        fol_tissue_field *field, fol_error *err)
{
    (void)h;
    return fol_tissue_onset_field(p, out, field, err);
}

int tissue_postbuckle_hooked(const fol_tissue_params *p, double from, double to, int nsteps, double amplitude,
                             const tissue_hooks *h, fol_tissue_result *onset, fol_tissue_field *field,
                             fol_tissue_post_step *steps, fol_tissue_frame_fn frame, void *ctx, fol_error *err)
{
    (void)h;
    return fol_tissue_postbuckle_field(p, from, to, nsteps, amplitude, onset, field, steps, frame, ctx, err);
}

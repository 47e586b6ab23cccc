/* folia: HDF5 results, the XDMF sidecar, checkpoints.
 *
 * A result file is built in memory and written by fol_h5_commit under a temporary name
 * (OUT.h5.tmp.<pid>), fsync'd and renamed to its final name, so a failed or interrupted
 * run never leaves a file that looks complete, and a full disk is a clear error.  Paths
 * inside the file are '/'-separated; missing parent groups are created. */
#ifndef FOLIA_IO_H
#define FOLIA_IO_H

#include <stddef.h>
#include <stdint.h>

#include "folia/api.h"
#include "folia/error.h"

typedef struct fol_h5 {
    int64_t file;          /* hid_t */
    char path[4096];       /* final name */
} fol_h5;

FOL_API int fol_h5_create(fol_h5 *h, const char *path, fol_error *err);
/* Write the file to disk (temp name, fsync, rename) and close it. */
FOL_API int fol_h5_commit(fol_h5 *h, fol_error *err);
/* Discard the file (after a failure): nothing is written. */
FOL_API void fol_h5_abort(fol_h5 *h);

FOL_API int fol_h5_group(fol_h5 *h, const char *group, fol_error *err);
/* Datasets: rank 1 or 2 (dims[1] ignored for rank 1). */
FOL_API int fol_h5_write_f64(fol_h5 *h, const char *path, const double *data,
                             int rank, const size_t *dims, fol_error *err);
FOL_API int fol_h5_write_i32(fol_h5 *h, const char *path, const int32_t *data,
                             int rank, const size_t *dims, fol_error *err);
FOL_API int fol_h5_write_i64(fol_h5 *h, const char *path, const int64_t *data,
                             int rank, const size_t *dims, fol_error *err);
FOL_API int fol_h5_write_u8(fol_h5 *h, const char *path, const uint8_t *data, size_t n, fol_error *err);
FOL_API int fol_h5_write_text(fol_h5 *h, const char *path, const char *text, fol_error *err);
/* Attributes on an existing object ("/" for the root). */
FOL_API int fol_h5_attr_text(fol_h5 *h, const char *obj, const char *name, const char *value, fol_error *err);
FOL_API int fol_h5_attr_f64(fol_h5 *h, const char *obj, const char *name, double value, fol_error *err);
FOL_API int fol_h5_attr_i64(fol_h5 *h, const char *obj, const char *name, int64_t value, fol_error *err);
FOL_API int fol_h5_attr_f64v(fol_h5 *h, const char *obj, const char *name, const double *v, size_t n, fol_error *err);

/* Reading (folia info, resume). */
FOL_API int fol_h5_open_read(fol_h5 *h, const char *path, fol_error *err);
FOL_API void fol_h5_close(fol_h5 *h);
FOL_API int fol_h5_exists(fol_h5 *h, const char *path);
FOL_API int fol_h5_read_text(fol_h5 *h, const char *path, char **text, fol_error *err);
FOL_API int fol_h5_read_attr_text(fol_h5 *h, const char *obj, const char *name, char **text, fol_error *err);
/* A numeric attribute as a double. */
FOL_API int fol_h5_read_attr_f64(fol_h5 *h, const char *obj, const char *name, double *v, fol_error *err);
FOL_API int fol_h5_read_u8(fol_h5 *h, const char *path, uint8_t **data, size_t *n, fol_error *err);
/* Read a whole numeric dataset converted to the named type ('d' double, 'i' int32,
 * 'l' int64, 'u' uint8); *data is malloc'd, *n the element count. */
FOL_API int fol_h5_read_array(fol_h5 *h, const char *path, char type, void **data, size_t *n, fol_error *err);

/* s as a JSON string literal (quotes, escapes) on f. */
FOL_API void fol_json_string(void *file /* FILE* */, const char *s);

/* Print a summary to f: the root attributes (provenance), then what extra (may be NULL)
 * prints (the modules that know the schema: scene, results, quality, ...), then the
 * layout (groups, datasets with shapes); json selects one JSON object instead of text,
 * extra adding its members as ", \"name\": value". */
typedef void (*fol_summary_extra)(const char *path, void *file /* FILE* */, int json);
FOL_API int fol_h5_summary(const char *path, int json, void *file /* FILE* */, fol_summary_extra extra,
                                   fol_error *err);

/* Write a file atomically (temp + rename): used for checkpoints and the XDMF sidecar. */
FOL_API int fol_write_file_atomic(const char *path, const void *data, size_t len, fol_error *err);

/* Create and remove the temporary file fol_write_file_atomic would write (PATH.tmp.PID):
 * proof, before a long computation, that its result can be written (FOL_EINPUT if not:
 * the path is the caller's choice). */
FOL_API int fol_probe_writable(const char *path, fol_error *err);

/* Remove PATH.tmp.PID files left by writers that no longer run (killed between write and
 * rename); returns how many were removed.  Files of live processes are kept. */
FOL_API int fol_remove_stale_temps(const char *path);

#endif

/* folia: status codes and error messages.
 *
 * Every library function that can fail returns an int status (FOL_OK == 0) and, when
 * given a non-NULL fol_error, leaves a human-readable message in it.  Nothing below
 * the CLI calls exit() or abort(). */
#ifndef FOLIA_ERROR_H
#define FOLIA_ERROR_H

#include <stddef.h>

#include "folia/api.h"

enum fol_status {
    FOL_OK = 0,
    FOL_EINPUT = 2,   /* bad user input: scene file, option, out-of-range value (CLI exit 2) */
    FOL_ENOMEM = 3,   /* allocation failed or a run would not fit in memory */
    FOL_EIO = 4,      /* file could not be read or written */
    FOL_ENUMERIC = 5, /* numerical failure: NaN, divergence, singular system, no bracket */
    FOL_ECAP = 6,     /* an iteration cap was reached and the scene made that an error */
    FOL_EINTERRUPT = 7/* stopped by a signal after writing a checkpoint */
};

#define FOL_ERROR_MSG_MAX 1024

typedef struct fol_error {
    int code;
    char msg[FOL_ERROR_MSG_MAX];
} fol_error;

/* Record code and a printf-style message in err (if err is non-NULL); returns code so
 * callers can write `return fol_error_set(err, FOL_EINPUT, "...", ...);`. */
FOL_API int fol_error_set(fol_error *err, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Prepend context ("while relaxing step 12: ") to an existing message; returns err->code. */
FOL_API int fol_error_prefix(fol_error *err, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

FOL_API void fol_error_clear(fol_error *err);

/* Short name of a status code ("bad input", "numerical failure", ...). */
FOL_API const char *fol_status_name(int code);

#endif

#include "folia/error.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

int fol_error_set(fol_error *err, int code, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
        err->code = code;
    }
    return code;
}

int fol_error_prefix(fol_error *err, const char *fmt, ...)
{
    if (!err)
        return FOL_OK;
    char head[FOL_ERROR_MSG_MAX], old[FOL_ERROR_MSG_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(head, sizeof head, fmt, ap);
    va_end(ap);
    memcpy(old, err->msg, sizeof old);
    snprintf(err->msg, sizeof err->msg, "%s%s", head, old);
    return err->code;
}

void fol_error_clear(fol_error *err)
{
    if (err) {
        err->code = FOL_OK;
        err->msg[0] = '\0';
    }
}

const char *fol_status_name(int code)
{
    switch (code) {
    case FOL_OK: return "ok";
    case FOL_EINPUT: return "bad input";
    case FOL_ENOMEM: return "out of memory";
    case FOL_EIO: return "i/o error";
    case FOL_ENUMERIC: return "numerical failure";
    case FOL_ECAP: return "iteration cap reached";
    case FOL_EINTERRUPT: return "interrupted";
    default: return "unknown error";
    }
}

/* folia: HDF5 results written atomically, and their summaries. */
#include "folia/io.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <hdf5.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* HDF5 prints its own error stack by default; folia reports through fol_error instead.
 * (This is HDF5-library state, set to the same value by every caller.) */
static void quiet_hdf5(void) { H5Eset_auto2(H5E_DEFAULT, NULL, NULL); }

/* Results are built in memory (HDF5 core driver, no backing store) and written to disk
 * in one go by fol_h5_commit: HDF5 never sees a full disk (its atexit handler crashes on
 * a file whose close failed), and the disk write is our own, checked, fsync'd and
 * renamed into place. */
int fol_h5_create(fol_h5 *h, const char *path, fol_error *err)
{
    quiet_hdf5();
    memset(h, 0, sizeof *h);
    h->file = -1;
    if (strlen(path) >= sizeof h->path)
        return fol_error_set(err, FOL_EINPUT, "%s: output path too long", path);
    snprintf(h->path, sizeof h->path, "%s", path);
    /* refuse an unwritable directory now, not after the computation */
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (slash)
        *(slash == dir ? slash + 1 : slash) = '\0';
    else
        snprintf(dir, sizeof dir, ".");
    if (access(dir, W_OK) != 0)
        return fol_error_set(err, FOL_EIO, "%s: cannot write the result file: directory %s: %s", path, dir,
                             strerror(errno));
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_fapl_core(fapl, 1 << 20, 0);
    hid_t f = H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
    H5Pclose(fapl);
    if (f < 0)
        return fol_error_set(err, FOL_ENOMEM, "%s: cannot create the result file in memory", path);
    h->file = f;
    return FOL_OK;
}

int fol_h5_commit(fol_h5 *h, fol_error *err)
{
    if (h->file < 0)
        return fol_error_set(err, FOL_EIO, "%s: result file is not open", h->path);
    hid_t f = (hid_t)h->file;
    H5Fflush(f, H5F_SCOPE_GLOBAL);
    ssize_t size = H5Fget_file_image(f, NULL, 0);
    void *image = size > 0 ? malloc((size_t)size) : NULL;
    int rc = FOL_OK;
    if (!image || H5Fget_file_image(f, image, (size_t)size) != size)
        rc = fol_error_set(err, image ? FOL_EIO : FOL_ENOMEM, "%s: cannot serialise the result file", h->path);
    H5Fclose(f);
    h->file = -1;
    if (!rc && (rc = fol_write_file_atomic(h->path, image, (size_t)size, err)))
        fol_error_prefix(err, "result file not written: ");
    free(image);
    return rc;
}

void fol_h5_abort(fol_h5 *h)
{
    if (h->file >= 0)
        H5Fclose((hid_t)h->file); /* in memory: nothing reached the disk */
    h->file = -1;
}

static hid_t lcpl(void)
{
    hid_t p = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(p, 1);
    return p;
}

int fol_h5_group(fol_h5 *h, const char *group, fol_error *err)
{
    if (fol_h5_exists(h, group))
        return FOL_OK;
    hid_t p = lcpl();
    hid_t g = H5Gcreate2((hid_t)h->file, group, p, H5P_DEFAULT, H5P_DEFAULT);
    H5Pclose(p);
    if (g < 0)
        return fol_error_set(err, FOL_EIO, "%s: cannot create group %s", h->path, group);
    H5Gclose(g);
    return FOL_OK;
}

static int write_ds(fol_h5 *h, const char *path, hid_t type, const void *data, int rank, const size_t *dims,
                    fol_error *err)
{
    hsize_t d[2] = {dims[0], rank > 1 ? dims[1] : 1};
    hid_t space = H5Screate_simple(rank, d, NULL);
    hid_t p = lcpl();
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    size_t total = d[0] * (rank > 1 ? d[1] : 1);
    if (total >= 4096) { /* compress the big arrays (frames, series) */
        hsize_t chunk[2] = {d[0] < 65536 ? d[0] : 65536, d[1]};
        if (chunk[0] == 0)
            chunk[0] = 1;
        H5Pset_chunk(dcpl, rank, chunk);
        H5Pset_shuffle(dcpl);
        H5Pset_deflate(dcpl, 4);
    }
    hid_t ds = H5Dcreate2((hid_t)h->file, path, type, space, p, dcpl, H5P_DEFAULT);
    herr_t w = ds >= 0 && total ? H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) : 0;
    if (ds >= 0)
        H5Dclose(ds);
    H5Pclose(dcpl);
    H5Pclose(p);
    H5Sclose(space);
    if (ds < 0)
        return fol_error_set(err, FOL_EIO, "%s: cannot create dataset %s (does it exist already?)", h->path, path);
    if (w < 0)
        return fol_error_set(err, FOL_EIO, "%s: cannot write dataset %s", h->path, path);
    return FOL_OK;
}

int fol_h5_write_f64(fol_h5 *h, const char *path, const double *data, int rank, const size_t *dims, fol_error *err)
{
    return write_ds(h, path, H5T_NATIVE_DOUBLE, data, rank, dims, err);
}

int fol_h5_write_i32(fol_h5 *h, const char *path, const int32_t *data, int rank, const size_t *dims, fol_error *err)
{
    return write_ds(h, path, H5T_NATIVE_INT32, data, rank, dims, err);
}

int fol_h5_write_i64(fol_h5 *h, const char *path, const int64_t *data, int rank, const size_t *dims, fol_error *err)
{
    return write_ds(h, path, H5T_NATIVE_INT64, data, rank, dims, err);
}

int fol_h5_write_u8(fol_h5 *h, const char *path, const uint8_t *data, size_t n, fol_error *err)
{
    return write_ds(h, path, H5T_NATIVE_UINT8, data, 1, &n, err);
}

/* Text is written as variable-length UTF-8 strings: h5py reads such attributes back as
 * str (fixed-length ones come back as bytes), and readers of either kind keep working
 * (read_string below takes both). */
static hid_t str_type(void)
{
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    H5Tset_cset(t, H5T_CSET_UTF8);
    return t;
}

int fol_h5_write_text(fol_h5 *h, const char *path, const char *text, fol_error *err)
{
    hid_t t = str_type();
    hid_t space = H5Screate(H5S_SCALAR);
    hid_t p = lcpl();
    hid_t ds = H5Dcreate2((hid_t)h->file, path, t, space, p, H5P_DEFAULT, H5P_DEFAULT);
    herr_t w = ds >= 0 ? H5Dwrite(ds, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, &text) : -1;
    if (ds >= 0)
        H5Dclose(ds);
    H5Pclose(p);
    H5Sclose(space);
    H5Tclose(t);
    if (w < 0)
        return fol_error_set(err, FOL_EIO, "%s: cannot write %s", h->path, path);
    return FOL_OK;
}

static int write_attr(fol_h5 *h, const char *obj, const char *name, hid_t type, hid_t space, const void *v,
                      fol_error *err)
{
    if (H5Aexists_by_name((hid_t)h->file, obj, name, H5P_DEFAULT) > 0)
        H5Adelete_by_name((hid_t)h->file, obj, name, H5P_DEFAULT);
    hid_t a = H5Acreate_by_name((hid_t)h->file, obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    herr_t w = a >= 0 ? H5Awrite(a, type, v) : -1;
    if (a >= 0)
        H5Aclose(a);
    if (w < 0)
        return fol_error_set(err, FOL_EIO, "%s: cannot write attribute %s of %s", h->path, name, obj);
    return FOL_OK;
}

int fol_h5_attr_text(fol_h5 *h, const char *obj, const char *name, const char *value, fol_error *err)
{
    hid_t t = str_type(), s = H5Screate(H5S_SCALAR);
    int rc = write_attr(h, obj, name, t, s, &value, err);
    H5Sclose(s);
    H5Tclose(t);
    return rc;
}

int fol_h5_attr_f64(fol_h5 *h, const char *obj, const char *name, double value, fol_error *err)
{
    hid_t s = H5Screate(H5S_SCALAR);
    int rc = write_attr(h, obj, name, H5T_NATIVE_DOUBLE, s, &value, err);
    H5Sclose(s);
    return rc;
}

int fol_h5_attr_i64(fol_h5 *h, const char *obj, const char *name, int64_t value, fol_error *err)
{
    hid_t s = H5Screate(H5S_SCALAR);
    int rc = write_attr(h, obj, name, H5T_NATIVE_INT64, s, &value, err);
    H5Sclose(s);
    return rc;
}

int fol_h5_attr_f64v(fol_h5 *h, const char *obj, const char *name, const double *v, size_t n, fol_error *err)
{
    hsize_t d = n;
    hid_t s = H5Screate_simple(1, &d, NULL);
    int rc = write_attr(h, obj, name, H5T_NATIVE_DOUBLE, s, v, err);
    H5Sclose(s);
    return rc;
}

/* ---- reading ------------------------------------------------------------------------ */

int fol_h5_open_read(fol_h5 *h, const char *path, fol_error *err)
{
    quiet_hdf5();
    memset(h, 0, sizeof *h);
    snprintf(h->path, sizeof h->path, "%s", path);
    if (access(path, R_OK) != 0)
        return fol_error_set(err, FOL_EINPUT, "%s: cannot read: %s", path, strerror(errno));
    if (H5Fis_hdf5(path) <= 0)
        return fol_error_set(err, FOL_EINPUT, "%s: not an HDF5 file (truncated or corrupted?)", path);
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0)
        return fol_error_set(err, FOL_EINPUT, "%s: cannot open as HDF5 (truncated or corrupted?)", path);
    h->file = f;
    return FOL_OK;
}

void fol_h5_close(fol_h5 *h)
{
    if (h->file >= 0)
        H5Fclose((hid_t)h->file);
    h->file = -1;
}

int fol_h5_exists(fol_h5 *h, const char *path)
{
    if (!strcmp(path, "/"))
        return 1;
    /* check every prefix: H5Lexists fails on a missing intermediate group */
    char buf[1024];
    snprintf(buf, sizeof buf, "%s", path);
    for (char *s = buf + 1;; s++) {
        if (*s == '/' || *s == '\0') {
            char c = *s;
            *s = '\0';
            if (H5Lexists((hid_t)h->file, buf, H5P_DEFAULT) <= 0)
                return 0;
            if (!c)
                return 1;
            *s = c;
        }
    }
}

/* Elements of an attribute's or dataset's dataspace (-1 on error). */
static long long element_count(hid_t obj, int is_attr)
{
    hid_t sp = is_attr ? H5Aget_space(obj) : H5Dget_space(obj);
    if (sp < 0)
        return -1;
    hssize_t n = H5Sget_simple_extent_npoints(sp);
    H5Sclose(sp);
    return (long long)n;
}

/* A scalar (one-element) string; anything else is refused, not read past its buffer. */
static int read_string(hid_t obj, int is_attr, char **text)
{
    if (element_count(obj, is_attr) != 1)
        return -1;
    hid_t t = is_attr ? H5Aget_type(obj) : H5Dget_type(obj);
    if (t < 0 || H5Tget_class(t) != H5T_STRING) {
        if (t >= 0)
            H5Tclose(t);
        return -1;
    }
    int rc = -1;
    if (H5Tis_variable_str(t) > 0) {
        char *v = NULL;
        hid_t mt = H5Tcopy(t); /* the file's character set: HDF5 converts none to another */
        if ((is_attr ? H5Aread(obj, mt, &v) : H5Dread(obj, mt, H5S_ALL, H5S_ALL, H5P_DEFAULT, &v)) >= 0 && v) {
            *text = strdup(v);
            H5free_memory(v);
            rc = *text ? 0 : -1;
        }
        H5Tclose(mt);
    } else {
        size_t n = H5Tget_size(t);
        char *buf = calloc(n + 1, 1);
        if (buf && (is_attr ? H5Aread(obj, t, buf) : H5Dread(obj, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf)) >= 0) {
            *text = buf;
            rc = 0;
        } else {
            free(buf);
        }
    }
    H5Tclose(t);
    return rc;
}

int fol_h5_read_text(fol_h5 *h, const char *path, char **text, fol_error *err)
{
    if (!fol_h5_exists(h, path))
        return fol_error_set(err, FOL_EINPUT, "%s: has no %s", h->path, path);
    hid_t d = H5Dopen2((hid_t)h->file, path, H5P_DEFAULT);
    int rc = d >= 0 ? read_string(d, 0, text) : -1;
    if (d >= 0)
        H5Dclose(d);
    return rc ? fol_error_set(err, FOL_EINPUT, "%s: %s is not readable text", h->path, path) : FOL_OK;
}

int fol_h5_read_attr_text(fol_h5 *h, const char *obj, const char *name, char **text, fol_error *err)
{
    if (H5Aexists_by_name((hid_t)h->file, obj, name, H5P_DEFAULT) <= 0)
        return fol_error_set(err, FOL_EINPUT, "%s: %s has no attribute %s", h->path, obj, name);
    hid_t a = H5Aopen_by_name((hid_t)h->file, obj, name, H5P_DEFAULT, H5P_DEFAULT);
    int rc = a >= 0 ? read_string(a, 1, text) : -1;
    if (a >= 0)
        H5Aclose(a);
    return rc ? fol_error_set(err, FOL_EINPUT, "%s: attribute %s of %s is not text", h->path, name, obj) : FOL_OK;
}

int fol_h5_read_attr_f64(fol_h5 *h, const char *obj, const char *name, double *v, fol_error *err)
{
    if (H5Aexists_by_name((hid_t)h->file, obj, name, H5P_DEFAULT) <= 0)
        return fol_error_set(err, FOL_EINPUT, "%s: %s has no attribute %s", h->path, obj, name);
    hid_t a = H5Aopen_by_name((hid_t)h->file, obj, name, H5P_DEFAULT, H5P_DEFAULT);
    int rc = a >= 0 && H5Aread(a, H5T_NATIVE_DOUBLE, v) >= 0 ? FOL_OK : -1;
    if (a >= 0)
        H5Aclose(a);
    return rc ? fol_error_set(err, FOL_EINPUT, "%s: cannot read attribute %s of %s", h->path, name, obj) : FOL_OK;
}

int fol_h5_read_array(fol_h5 *h, const char *path, char type, void **data, size_t *n, fol_error *err)
{
    hid_t mt;
    size_t es;
    switch (type) {
    case 'd': mt = H5T_NATIVE_DOUBLE; es = 8; break;
    case 'i': mt = H5T_NATIVE_INT32; es = 4; break;
    case 'l': mt = H5T_NATIVE_INT64; es = 8; break;
    default: mt = H5T_NATIVE_UINT8; es = 1; break;
    }
    if (!fol_h5_exists(h, path))
        return fol_error_set(err, FOL_EINPUT, "%s: has no %s", h->path, path);
    hid_t d = H5Dopen2((hid_t)h->file, path, H5P_DEFAULT);
    hid_t s = d >= 0 ? H5Dget_space(d) : -1;
    hssize_t count = s >= 0 ? H5Sget_simple_extent_npoints(s) : -1;
    int rc = FOL_OK;
    *data = NULL;
    if (count < 0) {
        rc = fol_error_set(err, FOL_EINPUT, "%s: cannot read %s", h->path, path);
    } else {
        *data = malloc(((size_t)count + 1) * es);
        *n = (size_t)count;
        if (!*data)
            rc = fol_error_set(err, FOL_ENOMEM, "out of memory reading %s", path);
        else if (count && H5Dread(d, mt, H5S_ALL, H5S_ALL, H5P_DEFAULT, *data) < 0) {
            free(*data);
            *data = NULL;
            rc = fol_error_set(err, FOL_EINPUT, "%s: %s is corrupted", h->path, path);
        }
    }
    if (s >= 0)
        H5Sclose(s);
    if (d >= 0)
        H5Dclose(d);
    return rc;
}

int fol_h5_read_u8(fol_h5 *h, const char *path, uint8_t **data, size_t *n, fol_error *err)
{
    return fol_h5_read_array(h, path, 'u', (void **)data, n, err);
}

/* ---- summary ------------------------------------------------------------------------- */

typedef struct summary_ctx {
    FILE *f;
    int json;
    int first;
} summary_ctx;

void fol_json_string(void *file, const char *s)
{
    FILE *f = file;
    fputc('"', f);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\')
            fprintf(f, "\\%c", c);
        else if (c == '\n')
            fputs("\\n", f);
        else if (c < 0x20)
            fprintf(f, "\\u%04x", c);
        else
            fputc(c, f);
    }
    fputc('"', f);
}

static herr_t visit(hid_t obj, const char *name, const H5O_info_t *info, void *op)
{
    summary_ctx *c = op;
    if (!strcmp(name, "."))
        return 0;
    char shape[128] = "";
    if (info->type == H5O_TYPE_DATASET) {
        hid_t d = H5Dopen2(obj, name, H5P_DEFAULT);
        hid_t s = H5Dget_space(d);
        hsize_t dims[8];
        int r = H5Sget_simple_extent_dims(s, dims, NULL);
        size_t u = 0;
        for (int i = 0; i < r && u < sizeof shape; i++)
            u += (size_t)snprintf(shape + u, sizeof shape - u, "%s%llu", i ? (c->json ? ", " : " x ") : "",
                                  (unsigned long long)dims[i]);
        if (r == 0)
            snprintf(shape, sizeof shape, c->json ? "" : "scalar");
        H5Sclose(s);
        H5Dclose(d);
    }
    if (c->json) {
        fprintf(c->f, "%s{\"path\": ", c->first ? "" : ", ");
        fol_json_string(c->f, name);
        fprintf(c->f, ", \"kind\": \"%s\"", info->type == H5O_TYPE_GROUP ? "group" : "dataset");
        if (info->type == H5O_TYPE_DATASET)
            fprintf(c->f, ", \"shape\": [%s]", shape);
        fputc('}', c->f);
    } else {
        fprintf(c->f, "  /%s%s%s%s\n", name, info->type == H5O_TYPE_GROUP ? "/" : "",
                info->type == H5O_TYPE_DATASET ? "  " : "", shape);
    }
    c->first = 0;
    return 0;
}

static herr_t attr_visit(hid_t loc, const char *name, const H5A_info_t *ainfo, void *op)
{
    (void)ainfo;
    summary_ctx *c = op;
    hid_t a = H5Aopen(loc, name, H5P_DEFAULT);
    hid_t t = H5Aget_type(a);
    char val[512] = "";
    int is_str = 0;
    if (H5Tget_class(t) == H5T_STRING) {
        char *s = NULL;
        if (read_string(a, 1, &s) == 0) {
            snprintf(val, sizeof val, "%s", s);
            free(s);
        }
        is_str = 1;
    } else if (H5Tget_class(t) == H5T_INTEGER) {
        long long v = 0, n = element_count(a, 1);
        if (n == 1 && H5Aread(a, H5T_NATIVE_LLONG, &v) >= 0) {
            snprintf(val, sizeof val, "%lld", v);
        } else {
            snprintf(val, sizeof val, "(%lld integers)", n);
            is_str = 1;
        }
    } else if (H5Tget_class(t) == H5T_FLOAT) {
        hid_t s = H5Aget_space(a);
        hssize_t n = H5Sget_simple_extent_npoints(s);
        H5Sclose(s);
        if (n == 1) {
            double v = 0;
            H5Aread(a, H5T_NATIVE_DOUBLE, &v);
            snprintf(val, sizeof val, "%.10g", v);
        } else {
            snprintf(val, sizeof val, "(%lld numbers)", (long long)n);
            is_str = 1;
        }
    }
    H5Tclose(t);
    H5Aclose(a);
    if (c->json) {
        fprintf(c->f, "%s", c->first ? "" : ", ");
        fol_json_string(c->f, name);
        fputs(": ", c->f);
        if (is_str)
            fol_json_string(c->f, val);
        else
            fputs(val, c->f);
    } else {
        fprintf(c->f, "  %-14s %s\n", name, val);
    }
    c->first = 0;
    return 0;
}

int fol_h5_summary(const char *path, int json, void *file, fol_summary_extra extra, fol_error *err)
{
    FILE *f = file;
    fol_h5 h;
    int rc = fol_h5_open_read(&h, path, err);
    if (rc)
        return rc;
    if (H5Aexists_by_name((hid_t)h.file, "/", "folia_version", H5P_DEFAULT) <= 0) {
        fol_h5_close(&h);
        return fol_error_set(err, FOL_EINPUT, "%s: an HDF5 file, but not a folia result (no folia_version attribute)", path);
    }
    summary_ctx c = {f, json, 1};
    if (json) {
        fputs("{\"file\": ", f);
        fol_json_string(f, path);
        fputs(", \"provenance\": {", f);
    } else {
        fprintf(f, "%s\nprovenance:\n", path);
    }
    H5Aiterate2((hid_t)h.file, H5_INDEX_NAME, H5_ITER_INC, NULL, attr_visit, &c);
    fputs(json ? "}" : "", f);
    /* what the file means before how it is laid out: the layout is the longest part */
    if (extra)
        extra(path, f, json);
    fputs(json ? ", \"objects\": [" : "contents:\n", f);
    c.first = 1;
    H5Ovisit2((hid_t)h.file, H5_INDEX_NAME, H5_ITER_INC, visit, &c, H5O_INFO_BASIC);
    fol_h5_close(&h);
    if (json)
        fputs("]}\n", f);
    return FOL_OK;
}

int fol_write_file_atomic(const char *path, const void *data, size_t len, fol_error *err)
{
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    FILE *f = fopen(tmp, "wb");
    if (!f)
        return fol_error_set(err, FOL_EIO, "%s: cannot write: %s", path, strerror(errno));
    size_t w = fwrite(data, 1, len, f);
    int bad = w != len || fflush(f) != 0 || fsync(fileno(f)) != 0;
    bad |= fclose(f) != 0;
    if (bad) {
        int e = errno;
        unlink(tmp);
        return fol_error_set(err, FOL_EIO, "%s: write failed (%s); the previous file is kept", path, strerror(e));
    }
    if (rename(tmp, path) != 0) {
        int e = errno;
        unlink(tmp);
        return fol_error_set(err, FOL_EIO, "%s: cannot rename into place: %s", path, strerror(e));
    }
    return FOL_OK;
}

int fol_probe_writable(const char *path, fol_error *err)
{
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    /* as fol_write_file_atomic opens it (truncating: a stale temp of a killed run whose pid
     * this process reuses is that writer's to replace, not a reason to refuse) */
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0)
        return fol_error_set(err, FOL_EINPUT, "%s: cannot create %s: %s", path, tmp, strerror(errno));
    close(fd);
    unlink(tmp);
    return FOL_OK;
}

/* Temp names are PATH.tmp.PID (above); a run killed between write and rename leaves
 * one behind.  Remove those whose writer no longer exists. */
int fol_remove_stale_temps(const char *path)
{
    char dir[4200];
    const char *slash = strrchr(path, '/');
    const char *base = slash ? slash + 1 : path;
    if (slash)
        snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
    else
        snprintf(dir, sizeof dir, ".");
    if (!dir[0])
        snprintf(dir, sizeof dir, "/");
    DIR *d = opendir(dir);
    if (!d)
        return 0;
    size_t bl = strlen(base);
    int removed = 0;
    for (struct dirent *e; (e = readdir(d));) {
        const char *nm = e->d_name;
        if (strncmp(nm, base, bl) || strncmp(nm + bl, ".tmp.", 5))
            continue;
        char *end;
        long pid = strtol(nm + bl + 5, &end, 10);
        if (*end || pid <= 0 || end == nm + bl + 5)
            continue;
        if (kill((pid_t)pid, 0) == 0 || errno != ESRCH)
            continue; /* its writer is alive (or not ours to judge) */
        char full[8500];
        snprintf(full, sizeof full, "%s/%s", dir, nm);
        removed += unlink(full) == 0;
    }
    closedir(d);
    return removed;
}

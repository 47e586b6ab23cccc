/* libFuzzer target: reading a result or checkpoint file whose HDF5 structure is intact
 * but whose contents are not what folia wrote (the default file target).
 *
 * The input is a list of edits applied through the HDF5 API to a valid checkpoint or
 * result written at start-up (first byte: which): delete an object, replace a dataset
 * by one of another type, rank, shape and contents, overwrite dataset bytes, set or
 * replace attributes (folia's names or others) with other types and values, rewrite
 * /scene/resolved.  The file is then read the ways folia reads one:
 *   - `folia info` (fol_h5_summary, as text and as JSON);
 *   - `folia run --resume` without SCENE: the scene parsed from /scene/resolved
 *     (fol_run_checkpoint_scene), and for a cheap single-clone scene fol_run resuming from
 *     the file (checkpoint checks, /checkpoint/sim, the frames) into a scratch directory.
 * fuzz_h5raw fuzzes the raw bytes instead (mostly libhdf5's decoder). */
#include <dirent.h>
#include <hdf5.h>
#include <signal.h>
#include <omp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "folia/io.h"
#include "folia/run.h"
#include "folia/scene.h"
#include "fuzz_file.h"

static char base_path[2][320];

#define MAX_OBJ 256
static char *objects[2][MAX_OBJ];
static int is_ds[2][MAX_OBJ];
static int n_obj[2];

static const char *run_scene =
    "[scene]\nname = fz\nstages = cells\nseed = 5\n"
    "[cells]\ninitial = single\nkappa = 2\nstop_cells = 8\nstop_factor = 0\nmax_steps = 4\n"
    "[output]\nframe_every = 1\nfinal_frame = true\n";

static herr_t collect(hid_t f, const char *name, const H5O_info_t *info, void *op)
{
    (void)f;
    int b = *(int *)op;
    if (n_obj[b] < MAX_OBJ) {
        objects[b][n_obj[b]] = strdup(name);
        is_ds[b][n_obj[b]] = info->type == H5O_TYPE_DATASET;
        n_obj[b]++;
    }
    return 0;
}

static void copy_file(const char *from, const char *to)
{
    FILE *a = fopen(from, "rb"), *b = fopen(to, "wb");
    if (!a || !b)
        abort();
    char buf[65536];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, a)) > 0)
        if (fwrite(buf, 1, n, b) != n)
            abort();
    fclose(a);
    fclose(b);
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_scratch_init();
    /* the two base files: a checkpoint (run stopped before its first step) and a result */
    fol_scene sc;
    fol_error err = {0};
    if (fol_scene_parse(&sc, run_scene, "fz.ini", NULL, 0, &err))
        goto fail;
    static volatile sig_atomic_t stop = 1;
    char p[400];
    snprintf(p, sizeof p, "%s/base.h5", dir);
    omp_set_num_threads(1); /* one thread: the library takes the caller's setting */
    fol_run_options o = {.output = p, .command_line = "fuzz_h5", .stop = &stop};
    fol_run_summary sum;
    if (fol_run(&sc, &o, &sum, &err) != FOL_EINTERRUPT)
        goto fail;
    snprintf(base_path[0], sizeof base_path[0], "%s/base0", dir);
    if (rename(sum.checkpoint, base_path[0]))
        abort();
    o.stop = NULL;
    snprintf(base_path[1], sizeof base_path[1], "%s/base1", dir);
    o.output = base_path[1];
    if (fol_run(&sc, &o, &sum, &err))
        goto fail;
    fol_scene_free(&sc);
    for (int b = 0; b < 2; b++) {
        hid_t f = H5Fopen(base_path[b], H5F_ACC_RDONLY, H5P_DEFAULT);
        H5Ovisit2(f, H5_INDEX_NAME, H5_ITER_INC, collect, &b, H5O_INFO_BASIC);
        H5Fclose(f);
    }
    return 0;
fail:
    fprintf(stderr, "fuzz_h5: cannot write the base files: %s\n", err.msg);
    abort();
}

typedef struct in_t {
    const uint8_t *p;
    size_t n, i;
} in_t;

static int more(const in_t *in) { return in->i < in->n; }
static unsigned byte(in_t *in) { return in->i < in->n ? in->p[in->i++] : 0; }

static const char *attr_names[] = {"kind", "folia_version", "kappa_index", "frame_steps", "step", "clone",
                                   "scene_name", "stages", "seed", "threads", "x"};
static const char *obj_names[] = {"/", "/checkpoint", "/scene", "/cells"};

/* A new dataset or attribute of a type, shape and contents drawn from the input. */
static void make_value(in_t *in, hid_t *type, hid_t *space, void **buf)
{
    static const hid_t *types[] = {&H5T_NATIVE_DOUBLE_g, &H5T_NATIVE_INT_g, &H5T_NATIVE_LLONG_g,
                                   &H5T_NATIVE_UCHAR_g, &H5T_NATIVE_FLOAT_g, &H5T_NATIVE_SHORT_g};
    unsigned k = byte(in) % 7;
    unsigned rank = byte(in) % 3;
    hsize_t d[2] = {byte(in) % 65, byte(in) % 9};
    size_t count = rank == 0 ? 1 : rank == 1 ? d[0] : d[0] * d[1];
    if (k == 6) {
        size_t len = byte(in) % 64 + 1;
        *type = H5Tcopy(H5T_C_S1);
        H5Tset_size(*type, len);
        rank = 0;
        count = len;
    } else {
        *type = H5Tcopy(*types[k]);
        count *= H5Tget_size(*type);
    }
    *space = rank == 0 ? H5Screate(H5S_SCALAR) : H5Screate_simple((int)rank, d, NULL);
    uint8_t *b = calloc(count + 1, 1);
    for (size_t i = 0; i < count && more(in); i++)
        b[i] = (uint8_t)byte(in);
    *buf = b;
}

static void edit(hid_t f, int base, in_t *in)
{
    unsigned op = byte(in) % 6;
    int k = n_obj[base] ? (int)(byte(in) % (unsigned)n_obj[base]) : 0;
    const char *obj = objects[base][k];
    switch (op) {
    case 0: /* delete an object */
        H5Ldelete(f, obj, H5P_DEFAULT);
        break;
    case 1: { /* replace a dataset by another of any type and shape */
        if (!is_ds[base][k])
            break;
        hid_t t, s;
        void *b;
        make_value(in, &t, &s, &b);
        if (H5Ldelete(f, obj, H5P_DEFAULT) >= 0) {
            hid_t ds = H5Dcreate2(f, obj, t, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
            if (ds >= 0) {
                H5Dwrite(ds, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, b);
                H5Dclose(ds);
            }
        }
        free(b);
        H5Tclose(t);
        H5Sclose(s);
        break;
    }
    case 2: { /* overwrite some bytes of a dataset in place */
        if (!is_ds[base][k])
            break;
        hid_t ds = H5Dopen2(f, obj, H5P_DEFAULT);
        if (ds < 0)
            break;
        hid_t t = H5Dget_type(ds), s = H5Dget_space(ds);
        size_t n = (size_t)H5Sget_simple_extent_npoints(s) * H5Tget_size(t);
        /* variable-length text holds pointers in memory: flipping them would crash HDF5
         * in this harness, not test folia (the file's bytes are edited elsewhere) */
        if (H5Tis_variable_str(t) > 0 || H5Tdetect_class(t, H5T_VLEN) > 0)
            n = 0;
        uint8_t *b = calloc(n + 1, 1);
        if (n && H5Dread(ds, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, b) >= 0) {
            size_t at = ((size_t)byte(in) << 8 | byte(in)) % n;
            size_t len = byte(in) % 16 + 1;
            for (size_t i = 0; i < len && at + i < n; i++)
                b[at + i] = (uint8_t)byte(in);
            H5Dwrite(ds, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, b);
        }
        free(b);
        H5Tclose(t);
        H5Sclose(s);
        H5Dclose(ds);
        break;
    }
    case 3: { /* an attribute of any type on a group or dataset */
        const char *on = byte(in) & 1 ? obj : obj_names[byte(in) % 4];
        const char *name = attr_names[byte(in) % (sizeof attr_names / sizeof *attr_names)];
        hid_t t, s;
        void *b;
        make_value(in, &t, &s, &b);
        if (H5Aexists_by_name(f, on, name, H5P_DEFAULT) > 0)
            H5Adelete_by_name(f, on, name, H5P_DEFAULT);
        hid_t a = H5Acreate_by_name(f, on, name, t, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        if (a >= 0) {
            H5Awrite(a, t, b);
            H5Aclose(a);
        }
        free(b);
        H5Tclose(t);
        H5Sclose(s);
        break;
    }
    case 4:   /* a text attribute or /scene/resolved, from the input */
    case 5: {
        size_t len = byte(in) % 200;
        char *txt = calloc(len + 1, 1);
        for (size_t i = 0; i < len && more(in); i++)
            txt[i] = (char)byte(in);
        hid_t t = H5Tcopy(H5T_C_S1);
        H5Tset_size(t, len + 1);
        hid_t s = H5Screate(H5S_SCALAR);
        if (op == 4) {
            const char *name = attr_names[byte(in) % 3];
            const char *on = !strcmp(name, "kappa_index") ? "/checkpoint/sim" : "/";
            if (H5Aexists_by_name(f, on, name, H5P_DEFAULT) > 0)
                H5Adelete_by_name(f, on, name, H5P_DEFAULT);
            hid_t a = H5Acreate_by_name(f, on, name, t, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
            if (a >= 0) {
                H5Awrite(a, t, txt);
                H5Aclose(a);
            }
        } else if (H5Ldelete(f, "/scene/resolved", H5P_DEFAULT) >= 0) {
            hid_t ds = H5Dcreate2(f, "/scene/resolved", t, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
            if (ds >= 0) {
                H5Dwrite(ds, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, txt);
                H5Dclose(ds);
            }
        }
        free(txt);
        H5Tclose(t);
        H5Sclose(s);
        break;
    }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    int base = data[0] & 1;
    copy_file(base_path[base], in_path);
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t f = H5Fopen(in_path, H5F_ACC_RDWR, H5P_DEFAULT);
    if (f < 0)
        abort();
    in_t in = {data, size, 1};
    for (int e = 0; e < 16 && more(&in); e++)
        edit(f, base, &in);
    if (H5Fclose(f) < 0)
        abort();
    fuzz_read_and_resume(in_path, out_path, dir, devnull);
    return 0;
}

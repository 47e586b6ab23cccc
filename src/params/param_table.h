/* Internal: the scene parameter table (src/params/param_table.c) as the scene parser
 * (src/params/scene.c) reads it: the rows (section, key, type, unit, range, role), the
 * accuracy presets, and fol_param_set, the one way a value written in a scene becomes a
 * parameter. */
#ifndef FOLIA_SRC_PARAM_TABLE_H
#define FOLIA_SRC_PARAM_TABLE_H

#include <stddef.h>

#include "folia/error.h"
#include "folia/params.h"

enum ptype { T_NUM, T_INT, T_LONG, T_U64, T_BOOL, T_CHOICE, T_LIST, T_VEC3, T_STAGES, T_STRING };

typedef struct param {
    const char *section, *key;
    enum ptype type;
    const char *unit;   /* unit in scene files */
    double scale;       /* scene value * scale = SI value stored in fol_params */
    const char *def;    /* default, in scene syntax; NULL: required or "not set" */
    double lo, hi;      /* allowed range in scene units (numbers, integers, lists) */
    int open_lo, open_hi;
    const char *choices;/* "a|b|c" for T_CHOICE and T_STAGES */
    size_t off;         /* offset of the value in fol_params */
    size_t count_off;   /* T_LIST: offset of the int element count */
    int max_len;        /* T_LIST: maximum length; T_STRING: buffer size */
    int required;       /* 1: the scene must set it */
    const char *doc;
    int role;           /* enum prole */
    int cell;           /* 1: a tissue.KEY setting of the cell (also the tissue command's --set) */
} param;

/* What a parameter does to a checkpointed run.  TRAJ: it shapes a clone's trajectory, so
 * it enters the clone checkpoint's hash (fol_params_trajectory_hash) and must match on
 * resume.  RUN (the default): it must match on resume (the result would mix two scenes)
 * but no clone depends on it.  RESUMABLE: a resumed run may change it (when to stop,
 * how often to checkpoint). */
enum prole { RUN = 0, TRAJ = 1, RESUMABLE = 2 };

/* Every scene parameter, one row each, in the order of the scene reference and of the
 * resolved text: fol_param_nrows rows, at most FOL_PARAM_MAX (a parse keeps the line that
 * set each parameter in an array of that size; param_table.c checks the bound). */
#define FOL_PARAM_MAX 256
extern const param fol_param_rows[];
extern const size_t fol_param_nrows;

/* Longest value text: a full list (FOL_MAX_LIST numbers of up to 24 characters). */
#define LIST_TEXT_MAX (FOL_MAX_LIST * 26 + 64)

/* One accuracy knob: its value under each preset (the table is in param_table.c). */
struct preset {
    const char *section, *key;
    const char *value[3]; /* draft, paper, reference */
};
extern const struct preset fol_param_presets[];
extern const size_t fol_param_npresets;

/* s without its leading and trailing white space (cut in place, within s). */
char *fol_param_trim(char *s);

/* Set parameter q of p from text.  where = "file:line" for messages. */
int fol_param_set(fol_params *p, const param *q, const char *text, const char *where, fol_error *err);

#endif

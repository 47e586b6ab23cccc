/* Internal: the scene parameter table (src/params/param_table.c) as the scene parser
 * (src/params/scene.c) reads it: the rows (section, key, type, unit, range, role), the
 * accuracy presets, and set_value, the one way a value written in a scene becomes a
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
 * resolved text.  N_PARAMS is a constant because a parse keeps the line that set each
 * parameter in an array; param_table.c checks it against the table (a new row counts
 * here too). */
#define N_PARAMS ((size_t)84)
extern const param params[];

/* Longest value text: a full list (FOL_MAX_LIST numbers of up to 24 characters). */
#define LIST_TEXT_MAX (FOL_MAX_LIST * 26 + 64)

/* One accuracy knob: its value under each preset (the table is in param_table.c). */
struct preset {
    const char *section, *key;
    const char *value[3]; /* draft, paper, reference */
};
#define N_PRESETS ((size_t)5)
extern const struct preset presets[];

/* s without its leading and trailing white space (cut in place, within s). */
char *trim(char *s);

/* Set parameter q of p from text.  where = "file:line" for messages. */
int set_value(fol_params *p, const param *q, const char *text, const char *where, fol_error *err);

#endif

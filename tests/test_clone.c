#include <criterion/criterion.h>
#include <string.h>

#include "folia/clone.h"

Test(clone, push_grow_and_permute)
{
    fol_clone c;
    cr_assert_eq(fol_clone_init(&c, 2, NULL), FOL_OK);
    for (int i = 0; i < 100; i++) {
        double p[3] = {i, 2.0 * i, -i};
        cr_assert_eq(fol_clone_push(&c, p, 0.01 * i, 0.1, 1e-5, i % 4, i % 2 ? -1 : i / 2,
                                    -1, 0, NULL, NULL), FOL_OK);
    }
    cr_assert_eq(c.n, 100);
    cr_assert(c.cap >= 100);
    size_t perm[100];
    for (size_t i = 0; i < 100; i++)
        perm[i] = 99 - i;
    cr_assert_eq(fol_clone_permute(&c, perm, NULL, NULL), FOL_OK);
    for (size_t i = 0; i < 100; i++) {
        int old = 99 - (int)i;
        cr_assert_eq(c.id[i], old);
        cr_assert_eq(c.pos[3 * i + 1], 2.0 * old);
        cr_assert_eq(c.g[i], 0.01 * old);
        cr_assert_eq(c.label[i], old % 4);
    }
    cr_assert_eq(fol_clone_set_marker_reference(&c, NULL), FOL_OK);
    cr_assert_eq(c.n_markers, 50);
    cr_assert_eq(c.marker_ref[3 * 7 + 0], 14.0); /* marker 7 is old cell 14 */
    fol_clone copy;
    cr_assert_eq(fol_clone_copy(&copy, &c, NULL), FOL_OK);
    cr_assert_eq(memcmp(copy.pos, c.pos, 300 * sizeof(double)), 0);
    cr_assert_eq(copy.next_id, 100);
    fol_clone_free(&copy);
    fol_clone_free(&c);
}

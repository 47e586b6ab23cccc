#include <criterion/criterion.h>
#include <math.h>

#include "core/linalg.h"

Test(linalg_kernels, inverse_solve_det_agree)
{
    double a[9] = {4, -2, 1, 3, 6, -4, 2, 1, 8};
    double inv[9], prod[9], x[3], b[3] = {1, -2, 3}, ax[3];
    double det = fol_inv3(a, inv);
    cr_assert_float_eq(det, fol_det3(a), 1e-12);
    cr_assert_float_eq(det, 4 * (48 + 4) + 2 * (24 + 8) + (3 - 12), 1e-12);
    fol_mul3(a, inv, prod);
    for (int i = 0; i < 9; i++)
        cr_assert_float_eq(prod[i], (i % 4 == 0) ? 1.0 : 0.0, 1e-14);
    cr_assert_eq(fol_solve3(a, b, x), 0);
    fol_mulv3(a, x, ax);
    for (int i = 0; i < 3; i++)
        cr_assert_float_eq(ax[i], b[i], 1e-13);
    double s[9] = {1, 2, 3, 2, 4, 6, 0, 0, 1};
    cr_assert_eq(fol_solve3(s, b, x), -1);
}

#include <criterion/criterion.h>
#include <string.h>

#include "folia/error.h"

Test(error, set_returns_code_and_formats)
{
    fol_error e;
    fol_error_clear(&e);
    int rc = fol_error_set(&e, FOL_EINPUT, "%s:%d: bad '%s'", "a.ini", 3, "x");
    cr_assert_eq(rc, FOL_EINPUT);
    cr_assert_eq(e.code, FOL_EINPUT);
    cr_assert_str_eq(e.msg, "a.ini:3: bad 'x'");
}

Test(error, prefix_keeps_old_message)
{
    fol_error e;
    fol_error_set(&e, FOL_ENUMERIC, "NaN at cell 4");
    cr_assert_eq(fol_error_prefix(&e, "step %d: ", 12), FOL_ENUMERIC);
    cr_assert_str_eq(e.msg, "step 12: NaN at cell 4");
}

Test(error, null_error_is_allowed)
{
    cr_assert_eq(fol_error_set(NULL, FOL_EIO, "x"), FOL_EIO);
    cr_assert_str_eq(fol_status_name(FOL_EIO), "i/o error");
}

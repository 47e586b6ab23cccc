/* The slower fault tests: SIGKILL at random points, SIGINT and SIGTERM, each followed by
 * --resume and a bitwise comparison with an uninterrupted run.  The helpers and the
 * scene are those of test_faults.c, with a longer run so the kills land at many points. */
#define FAULT_KILL_SUITE 1
#define FAULT_CELLS 160
#define FAULT_SUITE kill
#include "test_faults.c"

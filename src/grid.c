/* grid: not yet written */

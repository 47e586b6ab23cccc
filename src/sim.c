/* sim: not yet written */

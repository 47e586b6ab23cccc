/* growth: not yet written */

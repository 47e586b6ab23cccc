/* stability: not yet written */

/* ensemble: not yet written */

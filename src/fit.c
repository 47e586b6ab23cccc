/* fit: not yet written */

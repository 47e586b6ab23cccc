/* io: not yet written */

/* rng: not yet written */

/* progress: not yet written */

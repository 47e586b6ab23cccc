/* linalg: not yet written */

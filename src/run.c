/* run: not yet written */

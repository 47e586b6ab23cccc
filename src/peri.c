/* peri: not yet written */

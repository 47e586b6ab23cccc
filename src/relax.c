/* relax: not yet written */

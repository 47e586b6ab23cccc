/* scene: not yet written */

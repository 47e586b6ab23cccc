/* cli_stability: not yet written */

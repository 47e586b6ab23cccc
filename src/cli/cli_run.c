/* cli_run: not yet written */

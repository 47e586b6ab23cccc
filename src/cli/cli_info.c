/* cli_info: not yet written */

/* cli_vmf: not yet written */

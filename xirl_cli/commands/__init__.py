"""One module per ``xirl`` subcommand."""

"""The `xirl` command line: parse, validate, call xirl_core, print."""

"""The ``vrteach`` command line: one module per group of subcommands."""

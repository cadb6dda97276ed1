"""Subcommands of the ``spherify`` command line (one module each)."""

"""Subcommands of the ``capturability`` command-line tool, one module each."""

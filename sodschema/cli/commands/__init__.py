"""Subcommands of ``sod``; see :mod:`sodschema.cli`."""

"""The exit statuses of every ``sod`` command, in one place."""

EXIT_OK = 0
"""Every input went well."""
EXIT_FAILED = 1
"""Some input failed: it does not parse, or (validate, check) it has an error finding."""
EXIT_USAGE = 2
"""A bad command line (argparse's own code)."""
EXIT_INTERRUPTED = 130
"""Stopped by Ctrl-C (SIGINT): 128 plus the signal's number, as shells report it."""

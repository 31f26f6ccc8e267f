"""``python -m sodschema`` is the ``sod`` program."""

from .cli import run

run()

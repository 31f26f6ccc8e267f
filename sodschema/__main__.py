"""``python -m sodschema`` is the ``sod`` command."""

import sys

from .cli import main

sys.exit(main())

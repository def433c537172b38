"""``python -m kinverify``: the same as the ``kinverify`` command."""

import sys

from .cli import main

sys.exit(main())

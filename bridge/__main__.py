"""``python -m bridge`` is the ``graspbridge`` command."""

import sys

from .cli import main

sys.exit(main())

"""``python -m tethernet``: the ``tethernet`` command."""

import sys

from tethernet.cli import main

sys.exit(main())

"""``python -m stable_transport``: the command line (see :mod:`stable_transport.cli`)."""

import sys

from .cli import main

sys.exit(main())

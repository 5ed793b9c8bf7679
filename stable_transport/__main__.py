"""``python -m stable_transport``: the command line (see :mod:`stable_transport.cli`), with
the signal handlers installed first (:mod:`stable_transport._start`)."""

import sys

from ._start import main

sys.exit(main())

"""``python -m synth``: the ``synth`` command line (see :mod:`synth.cli`)."""

import sys

from .cli import main

sys.exit(main())

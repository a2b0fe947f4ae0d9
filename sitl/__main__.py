"""``python -m sitl`` runs the ``sitl`` command line."""

import sys

from sitl.cli import main

sys.exit(main())

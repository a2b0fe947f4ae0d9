"""``python -m offboard`` runs the ``offboard`` command line."""

import sys

from offboard.cli.main import main

sys.exit(main())

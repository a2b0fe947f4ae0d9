"""The ``sitl`` command line (the vehicle emulator).

The emulator itself is not built yet (issue 3); until then the command
says so and exits with status 2 instead of pretending to be a vehicle.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sitl`` console script."""
    parser = argparse.ArgumentParser(prog="sitl", description=__doc__.split("\n")[0])
    parser.parse_args(argv)
    print("sitl: the vehicle emulator is not implemented yet", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())

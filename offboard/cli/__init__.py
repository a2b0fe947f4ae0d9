"""The ``offboard`` command line: a module per subcommand, `offboard.cli.main`."""

from offboard.cli.main import main

__all__ = ["main"]

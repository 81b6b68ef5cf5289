"""``python -m eica_async`` is the ``eica`` command (how the launcher starts its groups)."""

import sys

from ._cli.cli import main

if __name__ == "__main__":
    sys.exit(main())

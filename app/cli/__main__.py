"""``python -m app.cli``: the same as the ``yanksim`` command."""

import sys

from .main import main

if __name__ == "__main__":
    sys.exit(main())

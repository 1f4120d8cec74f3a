"""``python -m mimetic.cli``: the same as the ``mimetic`` console script."""

import sys

from mimetic.cli import main

sys.exit(main())

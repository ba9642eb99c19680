"""``python -m sitl.cli``: the ``formation`` command line."""

import sys

from sitl.cli import main

sys.exit(main())

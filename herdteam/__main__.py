"""``python -m herdteam``: the ``herdteam`` command (herdteam.cli)."""

import sys

from herdteam.cli import main

sys.exit(main())

import sys

from herdteam.cli import main

sys.exit(main())

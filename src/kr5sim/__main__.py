"""`python -m kr5sim`: the `kr5sim` command."""

import sys

from kr5sim.app.cli import main

sys.exit(main())

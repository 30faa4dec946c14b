"""``python -m tensegrity_sim`` runs the command line."""

import sys

from tensegrity_sim.cli import main

sys.exit(main())

"""``python -m tensegrity_sim.cli`` runs the command line (as ``python -m tensegrity_sim``)."""

import sys

from tensegrity_sim.cli import main

sys.exit(main())

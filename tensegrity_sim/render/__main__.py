"""``python -m tensegrity_sim.render --worker JOB``: the subprocess of the GL fallback (internal).

The command line is ``tensegrity-sim render``; this entry point only renders a job (JSON) that
``tensegrity_sim.render.gl.run_in_subprocess`` hands over.
"""

import sys

from tensegrity_sim.render.gl import worker

if "--worker" in sys.argv:
    sys.exit(worker(sys.argv))
sys.exit("usage: tensegrity-sim render ... (python -m tensegrity_sim.render is internal)")

"""``python -m swarm_isac`` = the ``swarm-isac`` command."""

import sys

from swarm_isac.cli import main

sys.exit(main())

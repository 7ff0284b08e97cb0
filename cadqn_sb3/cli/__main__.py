"""``python -m cadqn_sb3.cli`` is the ``cadqn`` command."""

import sys

from cadqn_sb3.cli import main

sys.exit(main())

"""Deprecated alias of :mod:`cadqn_sb3.export.pretrained` (the packaging moved to
``cadqn_sb3.export``): ``python -m cadqn_sb3.training.pretrained`` still runs it, with a
warning, for one release."""

import sys
import warnings

from cadqn_sb3.export.pretrained import main

if __name__ == "__main__":
    warnings.warn(
        "python -m cadqn_sb3.training.pretrained is deprecated: use python -m cadqn_sb3.export.pretrained",
        FutureWarning,
        stacklevel=1,
    )
    sys.exit(main())

"""``python -m rcr_sumo``: the same as the ``rcr-sumo`` command."""

import sys

from rcr_sumo.cli import main

sys.exit(main())

"""``python -m learning.cli``: the ``territory`` command."""

import sys

from learning.cli import main

sys.exit(main())

"""``python -m zora`` is the ``zora`` command."""

import sys

from zora.cli import main

sys.exit(main())

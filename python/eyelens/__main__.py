"""``python -m eyelens``: the same as the ``eyelens`` command."""
import sys

from .cli import main

sys.exit(main())

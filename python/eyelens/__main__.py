"""``python -m eyelens``: the same as the ``eyelens`` command."""
import sys

from .cli import main

if __name__ == "__main__":  # importing the module (pkgutil, doctest) must not run the command
    sys.exit(main())

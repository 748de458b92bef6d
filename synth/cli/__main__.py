import sys

from . import main

if __name__ == "__main__":  # importing this module (e.g. the API docs build) must not run the CLI
    sys.exit(main())

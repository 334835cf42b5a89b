"""python -m formation_client: the `formation` command."""
import sys

from .cli import main

sys.exit(main())

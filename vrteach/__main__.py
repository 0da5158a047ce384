"""``python -m vrteach`` runs the command line."""

import sys

from vrteach.cli.main import main

sys.exit(main())

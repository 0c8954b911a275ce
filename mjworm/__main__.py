"""``python -m mjworm`` runs the command line."""

import sys

from mjworm.cli import main

sys.exit(main())

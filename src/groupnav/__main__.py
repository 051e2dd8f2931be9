import sys

from groupnav.cli import main

sys.exit(main())

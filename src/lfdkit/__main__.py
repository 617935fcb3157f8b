import sys

from lfdkit.cli import main

sys.exit(main())

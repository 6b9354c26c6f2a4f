import sys

from buv.report.cli import main

sys.exit(main())

import sys

from buv.bench import main

sys.exit(main())

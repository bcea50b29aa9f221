import sys

from fjr_symbolic.cli import main

sys.exit(main())

import sys

from ringseg.cli import main

sys.exit(main())

"""``python3 -m ringseg``: the command line; Ctrl-C while it starts is one line, like everywhere else."""

import sys

try:
    from ringseg.cli import entry
except KeyboardInterrupt:
    print("error: interrupted", file=sys.stderr)
    sys.exit(130)

entry()

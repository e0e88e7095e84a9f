"""python -m harness: the command-line entry point."""

import sys

try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while the libraries load: nothing has started
    print("interrupted", file=sys.stderr)
    raise SystemExit(130) from None

raise SystemExit(main())

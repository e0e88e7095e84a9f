"""python -m harness: the command-line entry point."""

from .cli import main

raise SystemExit(main())

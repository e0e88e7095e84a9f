"""python -m harness: the command-line entry point.

Until `cli.main` takes the signals over (`interrupts.install`), Ctrl-C or SIGTERM ends the
process at once with a quiet 128 + n: nothing has started, and a KeyboardInterrupt raised
while numpy, scipy or matplotlib initialise their C extensions can abort the interpreter.
"""

import os
import signal


def _stop_quietly(signal_number: int, _frame) -> None:
    os.write(2, b"interrupted\n")
    os._exit(128 + signal_number)


for _number in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_number, _stop_quietly)

from .cli import main  # noqa: E402

code = main()
# Ignored from here on: at exit Python puts back the default action of a signal it handles (not
# of an ignored one), so a second Ctrl-C while the interpreter shuts down would kill it.
for _number in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_number, signal.SIG_IGN)
raise SystemExit(code)

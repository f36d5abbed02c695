"""``mav-replan``: the researcher's command line (no ROS needed).

    mav-replan solve (--case N | --t-fail S --eta F | --state-file FILE) [--json]
    mav-replan solve ... --method general   (the multi-step downgrade baseline)
    mav-replan compare [--t-fail S --eta F | --n N --seed S] [--markdown FILE] [--csv FILE]
    mav-replan bench [--repeat K] [--json]
    mav-replan nominal [--out FILE]

User mistakes end with one line on stderr and exit status 2; a solve that does not converge or
does not verify prints its result and exits with status 1. Ctrl-C and SIGTERM end a command
alike, with its clean-up (a launch ends its node processes and removes its key; a Monte Carlo
keeps its finished shards) and status 130.

The arguments are declared in :mod:`.parser`, read in :mod:`.inputs`, the sub-commands are in
:mod:`.planning_commands`, :mod:`.study_commands` and :mod:`.graph_commands`, their text in
:mod:`.report`.
"""

from __future__ import annotations

import sys

from ..core.errors import InputError
from ..runtime.interrupt import sigterm_as_interrupt
from .parser import build_parser, check_ranges


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    check_ranges(parser, args)
    try:
        with sigterm_as_interrupt():
            return args.func(args)
    except InputError as exc:
        print(f"mav-replan: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mav-replan: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

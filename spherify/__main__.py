"""``spherify`` / ``python -m spherify``: the command line of :mod:`spherify.sim.cli`.

Kept outside ``spherify.sim`` so that an install without the ``[sim]`` extra says in one
line what to install instead of a traceback.
"""

from __future__ import annotations

import sys

from .errors import MissingExtraError


def main(argv: list[str] | None = None) -> int:
    try:
        from .sim.cli import main as cli_main
    except MissingExtraError as exc:
        print(f"spherify: {exc}", file=sys.stderr)
        return 2
    return cli_main(argv)


if __name__ == "__main__":
    sys.exit(main())

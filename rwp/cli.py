"""Command-line interface: ``rwp`` / ``python -m rwp``."""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="rwp", description=__doc__)
    parser.add_argument("command", choices=["version"])
    args = parser.parse_args(argv)
    if args.command == "version":
        from rwp import __version__

        print(__version__)
    return 0


if __name__ == "__main__":
    sys.exit(main())

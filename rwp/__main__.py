"""``python -m rwp``: the command-line interface."""

from rwp.cli import main

raise SystemExit(main())

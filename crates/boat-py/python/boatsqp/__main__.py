"""``python -m boatsqp``: see :mod:`boatsqp.cli`."""

from boatsqp.cli import main

raise SystemExit(main())

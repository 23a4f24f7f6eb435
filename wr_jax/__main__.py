"""``python -m wr_jax ...``: the ``wr-jax`` command line (wr_jax.cli)."""

from wr_jax.cli import main

raise SystemExit(main())

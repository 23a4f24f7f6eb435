"""``python -m wr_jax.sweep CONFIG ...`` is ``wr-jax sweep CONFIG ...`` (the command line:
wr_jax.cli)."""

if __name__ == "__main__":
    import sys

    from wr_jax.cli import main

    raise SystemExit(main(sys.argv[1:], prog="wr_jax.sweep", command="sweep"))

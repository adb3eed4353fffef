"""``python -m hybridplan.cli``: the ``hybridplan`` command."""

from . import main

if __name__ == "__main__":
    raise SystemExit(main())

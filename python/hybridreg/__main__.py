"""``python -m hybridreg``: the same command as the ``hybridreg`` console script."""

from hybridreg.cli.app import main

raise SystemExit(main())

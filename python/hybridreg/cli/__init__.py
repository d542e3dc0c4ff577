"""The ``hybridreg`` command line (entry point :func:`hybridreg.cli.app.main`)."""

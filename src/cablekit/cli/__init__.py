"""The ``cablekit`` command line."""


def run():  # placeholder replaced below
    raise SystemExit(0)

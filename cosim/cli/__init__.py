"""The ``hmcvt`` command line."""

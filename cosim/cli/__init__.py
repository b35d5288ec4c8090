"""The ``hmcvt`` command line: main (parser, ordered commands), common, one module per command.

Each command module has ``add(subparsers)`` and ``run(args)``; it may import every cosim layer
(the heavy ones inside functions, for start-up time) and nothing above cosim.cli.
"""

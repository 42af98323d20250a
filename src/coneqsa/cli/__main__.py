"""``python -m coneqsa.cli``: the same command line as the ``coneqsa`` script."""

from coneqsa.cli import main

main()

"""``python -m ridetherm`` — same as the ``ridetherm`` console script."""

from .cli import main

main()

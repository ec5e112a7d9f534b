"""``python -m rockslide``: the command line."""

from .cli import run

run()

"""`python -m ropekit`: the command line."""

from .cli import console

console()

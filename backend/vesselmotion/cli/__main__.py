"""``python -m vesselmotion.cli``: the same command line as ``vesselmotion``."""

from . import main

main()

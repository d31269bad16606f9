"""``python -m neuromanip.cli``: the ``neuromanip`` command."""

from neuromanip.cli import main

main()

"""``python -m rollnip``: the same as the ``rollnip`` command."""

from ._cli import main

main()

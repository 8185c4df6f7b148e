"""``python -m locotest.cli``: the ``locotest`` command."""
from . import main

main()

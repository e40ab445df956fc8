"""``python -m nnverify COMMAND ...``: the same as the ``nnverify`` console script."""

import sys

from nnverify.cli.main import main

sys.exit(main())

"""Sub-command modules of the ``nnverify`` CLI; each exposes ``add_parser`` and ``run``."""

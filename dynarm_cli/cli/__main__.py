"""``python -m dynarm_cli.cli`` runs the ``dynarm`` command."""

from dynarm_cli.cli.main import entry

entry()

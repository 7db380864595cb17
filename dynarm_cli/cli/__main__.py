"""``python -m dynarm_cli.cli`` runs the ``dynarm`` command."""

from dynarm_cli.cli.main import entry

if __name__ == "__main__":
    entry()

"""``dynarm solvers``: what is installed."""

from __future__ import annotations

import typer

from dynarm_cli.cli.app import app


@app.command()
def solvers() -> None:
    """List the installed QP backends."""
    from dynarm_cli.control.solvers import installed_solvers

    for name in installed_solvers():
        typer.echo(name)

"""Command-line interface (typer). Nothing in the package imports it."""

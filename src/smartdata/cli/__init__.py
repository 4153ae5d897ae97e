"""The ``smart`` command line: typer sub-commands, each a thin call into one library function."""

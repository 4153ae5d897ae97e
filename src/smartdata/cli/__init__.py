"""smartdata's command-line sub-commands (typer groups, one module per group, each a thin call into the library).

The one `smart` app that registers them lives in the upper package: `smartmodel.cli.app`.
"""

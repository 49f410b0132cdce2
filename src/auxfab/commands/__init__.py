"""CLI commands, one module each (``NAME``, ``HELP``, ``add_parser``, ``run``)."""

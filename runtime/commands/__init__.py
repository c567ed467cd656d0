"""Sub-commands of ``mechgen``: one module each, discovered automatically."""

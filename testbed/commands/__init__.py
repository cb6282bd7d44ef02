"""CLI subcommands: each module has ``register(subparsers)`` that adds its
parsers and sets ``func`` (called with the parsed namespace, returns an exit code)."""

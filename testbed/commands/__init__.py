"""CLI subcommands: each module has ``register(subparsers)`` that adds its
parsers and sets ``func`` (called with the parsed namespace, returns an exit code)."""

FORCE_HELP = "replace --out if the testbed wrote it (docs/design.md, \"The run directory\")"
"""The help of every ``--force``: the rule of ``testbed.run.recorder``."""

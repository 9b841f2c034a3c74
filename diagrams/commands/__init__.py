"""One module per ``ckm`` command (or family of commands); each has ``register(subparsers)``, which adds its
parsers with their ``func``."""

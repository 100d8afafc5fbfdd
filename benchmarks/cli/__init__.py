"""The `mgu` command: its parsers, one module per family of subcommands, and what they share."""

"""The `hyreach` command line."""

"""Operator-facing clients: the `hyreach` command line (and later the Python client, web page)."""

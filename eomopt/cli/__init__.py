"""Command-line interface (``eomopt``)."""

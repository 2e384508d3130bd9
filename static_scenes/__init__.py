"""Shipped scenario files (TOML). Located at run time through ``importlib.resources``."""

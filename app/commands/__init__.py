"""The command line and the benches."""

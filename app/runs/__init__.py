"""Headless runs: the session (the one step driver), traces, playback, plots and the paper
figures."""

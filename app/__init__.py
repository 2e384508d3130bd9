"""The user-facing layer of stepsafe: CLI, paper figures, benchmarks, playback and web app."""

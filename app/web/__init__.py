"""The web app: the server, the live loop, edits, the scene mirror and the GUI."""

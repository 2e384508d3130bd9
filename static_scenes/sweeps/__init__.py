"""Shipped sweep files (``stepsafe sweep run static_clutter``)."""

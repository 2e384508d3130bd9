"""Scene files: the format, its schema, loading and dumping."""

"""hgdl."""

"""The case file: its schema, reading and validation."""

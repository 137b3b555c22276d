"""The path-detail command line."""

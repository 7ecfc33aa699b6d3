"""Readers and writers, one module per format; ``formats`` picks one by file name."""

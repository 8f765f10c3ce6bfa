"""The command line's face: help text, the one way a bad value is refused, output-path checks."""

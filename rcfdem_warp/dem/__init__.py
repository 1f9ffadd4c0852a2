"""dem subpackage."""

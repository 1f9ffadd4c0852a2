"""ibm subpackage."""

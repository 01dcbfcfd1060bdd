"""Python-kind sweep jobs used by the sweep tests (not shipped in the package)."""

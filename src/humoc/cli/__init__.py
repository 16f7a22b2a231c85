"""The ``humoc`` command line."""

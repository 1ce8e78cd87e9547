"""Build-time code of the package (setup.py and the PEP 517 backend); never installed."""

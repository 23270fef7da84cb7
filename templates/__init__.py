"""Package data of lmpdem (read through importlib.resources; see lmpdem/resources.py)."""

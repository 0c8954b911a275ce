"""The MJCF scene files of models/, shipped as package data (read through importlib.resources)."""

"""The scenario files of tasks/, shipped as package data (read through importlib.resources)."""

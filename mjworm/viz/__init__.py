"""Pictures of a run: the paper's figures and headless video."""

"""The model's pure parts: parameters, gaits, controller, transition, spikes, the closed loop.

numpy and numba only: no MuJoCo, no files.
"""

"""Running a scenario: loading it, stepping, batches, recording, results and their files."""

#: The engines a run can use (``mjworm.sim.run.make_physics``), and the default one; here,
#: where the command line's options read them without loading the engines.
BACKENDS = ("mujoco", "ode")
DEFAULT_BACKEND = "mujoco"

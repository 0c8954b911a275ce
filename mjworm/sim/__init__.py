"""Running a scenario: loading it, stepping, batches, recording, results and their files."""

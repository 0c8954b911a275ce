"""Studies built on runs: gait ranking, sweeps, cross-validation of the engines, benchmarks."""

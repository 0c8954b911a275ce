"""The physics engines that integrate the worm: the analytic ODE and MuJoCo."""

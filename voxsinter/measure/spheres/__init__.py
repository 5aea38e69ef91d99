"""V_V^S, S_V^SV and S_V^SS computed on the spheres: Monte Carlo, quasi-Monte Carlo and exact."""

"""`mgu perf`: speed figures of the simulator and the policies."""

"""The studies `mgu table`, `mgu occlusion` and `mgu robustness` run: rows, cells, the engine, a cluster."""

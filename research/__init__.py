"""The studies' probes, reports and speed scripts (`python -m research.NAME`); the product imports none of them."""

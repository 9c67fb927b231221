"""The co-simulation tests use the session fixtures of tests/conftest.py (toy_fmus, paper_fmus, fmu_cache)."""

"""fmu_src package."""

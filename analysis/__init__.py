"""Analysis: reads the run directories' result files only (never the simulator)."""

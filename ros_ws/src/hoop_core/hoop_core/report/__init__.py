"""Run metrics (summary.json) and the paper's figures, from any run's time series."""

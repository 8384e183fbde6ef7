"""`hoop-sweep`: Monte Carlo studies of the closed loop (SPEC §9, issue #15).

One module per job: `spec` (the YAML spec, validated before any trial runs), `trial`
(a trial as a pure function of (spec, index)), `late` (the late-command plant wrapper),
`criteria` (the vision objectives), `store` (trials.parquet, incremental, resumable),
`backends` (local process pool or Ray), `report` (report.md and PNGs), `cli`.
"""

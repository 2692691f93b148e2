"""Monte Carlo campaigns: many seeded, perturbed closed-loop runs, each monitored, on Dask.

One module per concern:
  perturb   the perturbation keys (`--perturb KEY=VALUES`), their units and the grid
  spec      the missions with their compiled modules (`Target`), the runs and their seeds
  worker    one run where it executes: simulate, monitor, one JSON line
  execute   where runs execute: a Dask LocalCluster or scheduler (`OnDask`), or `Serial`
  store     `runs.jsonl`, written as runs finish; `--resume` continues it
  summary   the table per mission and point, worst margins, commands that repeat failures
  figures   distributions and failure rate against the perturbation level
  run       all of it in order

The physics of the perturbations is `swarmspec.simulation.disturbance`. The layer sits
above simulation and the monitor (it runs and checks runs) and below the pipeline, which
compiles the missions it is given (`pipeline.campaign_target`).
"""

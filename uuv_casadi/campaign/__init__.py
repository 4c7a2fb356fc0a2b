"""Monte Carlo docking campaigns: sampled trials over currents and faults, run on Dask.

The ``campaign:`` section of a scenario is `uuv_casadi.scenario.sampling`. `trials` draws
and runs one trial; `runner` schedules a campaign and summarises it; `command` is the
``uuv-casadi montecarlo`` command.
"""

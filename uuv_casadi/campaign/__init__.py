"""Monte Carlo docking campaigns: sampled trials over currents and faults, run on Dask.

`config` holds the ``campaign:`` section of a scenario (imported by `uuv_casadi.scenario`,
so this package's ``__init__`` imports nothing that imports the scenario). `trials` draws
and runs one trial; `runner` schedules a campaign and summarises it; `cli` is the
``uuv-casadi montecarlo`` command.
"""

from uuv_casadi.campaign.config import TABLE3_CURRENTS, CampaignConfig

__all__ = ["TABLE3_CURRENTS", "CampaignConfig"]

"""Controller campaigns: one scenario flown for several controller configurations × seeds × variations.

``python -m sim compare`` (:mod:`sim.campaign.cli`) is the command line. The pieces:

- :mod:`sim.campaign.spec`: configurations (``pure``, ``bl:ε``, ``dz:ε``, ``pd``, a scenario file …), variations
  (``mass+20``, ``inertia-30``, ``step3@10``, ``rotor0.7@10``, ``estimated``, ``noise5`` …) and the plan of every
  flight, all checked before the first flight starts (:class:`CampaignError`);
- :mod:`sim.campaign.worker`: one flight in a fresh process, reduced to its metrics and its attitude-error trace;
- :mod:`sim.campaign.run`: the pool of worker processes, the progress bar, the results in plan order;
- :mod:`sim.campaign.stats`: median / p95 / worst per metric, the boundary-layer trade-off, ASMC / PD ratios;
- :mod:`sim.campaign.tables` and :mod:`sim.campaign.plots`: campaign.md and the figures;
- :mod:`sim.campaign.output`: campaign.json, traces.npz and the rest, written in one place.

Every flight goes through the in-process runner :func:`sim.runner.fly`; nothing here imports the flight controller.
"""

from sim.campaign.spec import CampaignError, CampaignSpec, Config, Variation, parse_config, parse_variation

__all__ = ["CampaignError", "CampaignSpec", "Config", "Variation", "parse_config", "parse_variation"]
